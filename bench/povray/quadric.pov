// A quadric, for POV-Ray 3.7; quadric.ray is the same picture in Prism (z
// negated: POV <x,y,z> is Prism (x,y,-z)). The hyperboloid of one sheet
// x^2 - y^2 + z^2 = 1/4 about y, clipped to the cube [-1,1]^3 as Prism clips
// every quadric: open at both ends, its inside seen through the top.
#version 3.7;
global_settings { assumed_gamma 1.0 max_trace_level 5 ambient_light rgb 1 }
camera { perspective location <0, 3, -4> look_at <0, 0, 0> angle 40 right x up y }
light_source { <-2, 5, -3> color rgb 1 }
plane { y, -1 pigment { color rgb 0.8 } finish { ambient 0.1 diffuse 0.9 } }
quadric { <1, -1, 1>, <0, 0, 0>, <0, 0, 0>, -0.25
  clipped_by { box { <-1, -1, -1>, <1, 1, 1> } }
  pigment { color rgb <0.4, 0.8, 0.5> } finish { ambient 0.1 diffuse 0.9 } }
