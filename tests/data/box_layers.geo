// Test geometry for tests/mesh3d.rs: a W x T x H box (x width, y thickness,
// z height, metres) made of two layers stacked in z, built with Gmsh's
// built-in kernel by extrusion (no OpenCASCADE needed).
// Physical groups: surfaces "bottom" (z = 0) and "top" (z = H), volumes
// "lower" (0 <= z <= H/2) and "upper" (H/2 <= z <= H), point "corner" (origin),
// curve "front_bottom_edge" (y = 0, z = 0).
W = 0.04;
T = 0.03;
H = 0.02;
lc = 0.008;
Mesh.CharacteristicLengthMax = lc;

Point(1) = {0, 0, 0, lc};
e[] = Extrude {W, 0, 0} { Point{1}; };
s[] = Extrude {0, T, 0} { Line{e[1]}; };
v1[] = Extrude {0, 0, H / 2} { Surface{s[1]}; };
v2[] = Extrude {0, 0, H / 2} { Surface{v1[0]}; };

Physical Point("corner") = {1};
Physical Curve("front_bottom_edge") = {e[1]};
Physical Surface("bottom") = {s[1]};
Physical Surface("top") = {v2[0]};
Physical Volume("lower") = {v1[1]};
Physical Volume("upper") = {v2[1]};
