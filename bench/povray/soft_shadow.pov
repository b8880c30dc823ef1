// A sphere's soft shadow under a disk light, for POV-Ray 3.7; soft_shadow.ray
// is the same picture in Prism (z negated: POV <x,y,z> is Prism (x,y,-z)).
#version 3.7;
global_settings { assumed_gamma 1.0 max_trace_level 5 ambient_light rgb 1 }
camera { perspective location <0, 2.2, -4> look_at <0, 0.6, 0> angle 40 right x up y }
// A horizontal disk of radius 0.5 at height 3: a 17 x 17 array made round,
// every element sampled (no adaptive: POV-Ray's adaptive 0 cuts the penumbra).
light_source { <0, 3, 0> color rgb 1
  area_light <1, 0, 0>, <0, 0, 1>, 17, 17 circular }
plane { y, 0 pigment { color rgb 0.8 } finish { ambient 0.1 diffuse 0.9 } }
sphere { <0.3, 1.0, 0.2>, 0.5 pigment { color rgb <0.5, 0.6, 0.9> } finish { ambient 0.1 diffuse 0.9 } }
