// The torus, for POV-Ray 3.7; torus.ray is the same picture in Prism (z
// negated: POV <x,y,z> is Prism (x,y,-z)). POV's torus lies about y, as
// Prism's course torus does: torus { 1, 0.5 } is Prism's scale(2, torus {}).
#version 3.7;
global_settings { assumed_gamma 1.0 max_trace_level 5 ambient_light rgb 1 }
camera { perspective location <0, 3, -4> look_at <0, 0.2, 0> angle 40 right x up y }
light_source { <-2, 5, -3> color rgb 1 }
plane { y, -0.5 pigment { color rgb 0.8 } finish { ambient 0.1 diffuse 0.9 } }
torus { 1, 0.5 pigment { color rgb <0.9, 0.5, 0.3> } finish { ambient 0.1 diffuse 0.9 } translate <0, 0.2, 0> }
