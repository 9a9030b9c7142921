// Half (y >= 0) of a three-chamber trunk with rounded chambers, for the mesh-convergence
// experiment of docs/notes/2026-12-24-rounded-chambers.md (Gmsh 4.8, OpenCASCADE kernel).
//
// The paper trunk's outer cone (0.195 m long, radius 0.013 m at z = 0 to 0.005 m at the tip)
// with three chambers at 0, 120 and 240 degrees. Each chamber is a bore whose axis passes
// through 0.5 r(z) and whose radius is 0.25 r(z) (so the outer wall, the core and the bore
// are each a quarter of the local radius), closed by two spheres tangent to the bore, the
// floor's lowest point at z = 0.01 m and the roof's highest at z = 0.175 m: no edge of the
// chamber is sharp. Cut at y = 0 and meshed with quadratic (curved, optimized) tetrahedra of
// size a r(z); the scenario mirrors it back ([mesh] mirror = "y"), so the mesh is exactly
// symmetric.
//
//   gmsh -3 benches/geometry/rounded-chambers-half.geo -setnumber a 0.25 -format msh41 \
//        -o target/rounded/half.msh
SetFactory("OpenCASCADE");
DefineConstant[ a = 0.25 ];
L = 0.195; R0 = 0.013; R1 = 0.005;
c = 0.5; b = 0.25; za = 0.01; zb = 0.175;
s = (R1 - R0) / L;
Cone(1) = {0, 0, 0, 0, 0, L, R0, R1};
For k In {0:2}
  th = k * 2 * Pi / 3;
  // The bore's end circles at z = e1, e2, found by fixed-point iteration so that the
  // tangent spheres reach exactly za and zb.
  e1 = za; e2 = zb;
  For it In {1:4}
    x1 = c * (R0 + s * e1); x2 = c * (R0 + s * e2);
    r1 = b * (R0 + s * e1); r2 = b * (R0 + s * e2);
    ax = x2 - x1; az = e2 - e1; al = Sqrt(ax * ax + az * az);
    ta = (r1 - r2) / al; ca = 1 / Sqrt(1 + ta * ta);
    e1 = za + r1 / ca + r1 * ta * az / al;
    e2 = zb - r2 / ca + r2 * ta * az / al;
  EndFor
  x1 = c * (R0 + s * e1); x2 = c * (R0 + s * e2);
  r1 = b * (R0 + s * e1); r2 = b * (R0 + s * e2);
  ax = x2 - x1; az = e2 - e1; al = Sqrt(ax * ax + az * az);
  ta = (r1 - r2) / al; ca = 1 / Sqrt(1 + ta * ta);
  Cone(10 + 3*k) = {x1*Cos(th), x1*Sin(th), e1, ax*Cos(th), ax*Sin(th), az, r1, r2};
  // A sphere tangent to a cone of half-angle atan(ta) at an end circle of radius r has
  // radius r / cos and its centre r tan behind the circle, on the axis.
  f1 = r1 * ta / al; f2 = r2 * ta / al;
  Sphere(11 + 3*k) = {(x1 - f1 * ax)*Cos(th), (x1 - f1 * ax)*Sin(th), e1 - f1 * az, r1 / ca};
  Sphere(12 + 3*k) = {(x2 - f2 * ax)*Cos(th), (x2 - f2 * ax)*Sin(th), e2 - f2 * az, r2 / ca};
EndFor
ch() = BooleanUnion{ Volume{10}; Delete; }{ Volume{11:18}; Delete; };
body() = BooleanDifference{ Volume{1}; Delete; }{ Volume{ch()}; Delete; };
Box(100) = {-0.02, 0, -0.01, 0.04, 0.02, 0.22};
half() = BooleanIntersection{ Volume{body()}; Delete; }{ Volume{100}; Delete; };
Physical Volume("body") = {half()};
// Element size proportional to the local radius, so every height is meshed alike.
Field[1] = MathEval;
Field[1].F = Sprintf("%g * (%g - %g * z)", a, R0, -s);
Background Field = 1;
Mesh.MeshSizeExtendFromBoundary = 0;
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;
Mesh.ElementOrder = 2;
Mesh.SecondOrderLinear = 0;
Mesh.HighOrderOptimize = 2;
