//! The cantilever of the mechanics tests as scenario text: a beam of length `l` along x with a
//! square `h × h` section, clamped at x = 0, its effector at the centre of the end face, and
//! optionally a dead tip load spread over the end face's nodes.

/// The beam's geometry, mesh and material.
#[derive(Debug, Clone, Copy)]
pub struct Beam {
    /// Element order (1 or 2).
    pub order: usize,
    /// Length (m).
    pub l: f64,
    /// Side of the square section (m).
    pub h: f64,
    /// Cells along x, y and z.
    pub cells: [usize; 3],
    /// `[material] model`.
    pub material: &'static str,
    /// Young's modulus (Pa).
    pub young: f64,
    /// Poisson's ratio.
    pub poisson: f64,
}

/// Trapezoidal weight of grid line `j` of `n` cells (the weights of a row sum to 1).
pub fn weight(j: usize, n: usize) -> f64 {
    if j == 0 || j == n {
        0.5 / n as f64
    } else {
        1.0 / n as f64
    }
}

impl Beam {
    /// `[mesh]`, `[material]`, `[fixed]` (the x = 0 face) and `[effector]`.
    pub fn text(&self) -> String {
        let [nx, ny, nz] = self.cells;
        let Beam {
            order,
            l,
            h,
            material,
            young,
            poisson,
            ..
        } = *self;
        format!(
            r#"
[mesh]
generator = "beam"
order = {order}
size = [{l}, {h}, {h}]
cells = [{nx}, {ny}, {nz}]

[material]
model = "{material}"
young = {young}
poisson = {poisson}

[fixed]
box = [[0.0, 0.0, 0.0], [0.0, {h}, {h}]]

[effector]
point = [{l}, {c}, {c}]
"#,
            c = h / 2.0
        )
    }

    /// A dead load of `p` N along −z on the end face: `[[loads.point]]` at its grid nodes with
    /// the trapezoidal weights of a uniform traction.
    pub fn tip_load(&self, p: f64) -> String {
        let [_, ny, nz] = self.cells;
        let mut s = String::new();
        for j in 0..=ny {
            for k in 0..=nz {
                let (y, z) = (self.h * j as f64 / ny as f64, self.h * k as f64 / nz as f64);
                let f = -p * weight(j, ny) * weight(k, nz);
                s.push_str(&format!(
                    "[[loads.point]]\nat = [{}, {y}, {z}]\nforce = [0.0, 0.0, {f:e}]\n",
                    self.l
                ));
            }
        }
        s
    }
}
