//! The per-ray optimality test. Ray i promises p_i = argmin ‖p − v_i‖ over the workspace, so no
//! known equilibrium w may lie closer to its target v_i than p_i does:
//! c_i = min_w ‖w − v_i‖ − d_i ≥ −tol, d_i = ‖p_i − v_i‖. The driver checks it against every
//! point it found and its seeds (the certificate in `summary.json`), `report` and `verify`
//! against a forward cloud.

use super::boundary::{BoundaryPoint, CsvPoint, read_csv};
use crate::error::{Error, Result};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Rows listed by name in a [`ClosestPointCheck`] (the rest are counted).
const MAX_LISTED: usize = 50;

/// One promise to check: row `row` claims `d` (m) is the least distance to target `v` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Promise {
    /// Row index (of `boundary.csv`).
    pub row: usize,
    /// Parent ray of the row.
    pub ray: usize,
    /// The target (m).
    pub v: Vector3<f64>,
    /// The claimed least distance (m).
    pub d: f64,
}

impl Promise {
    /// The promise of a solved row of a run: its target and distance.
    pub fn of(p: &BoundaryPoint) -> Promise {
        Promise {
            row: p.index,
            ray: p.parent,
            v: p.v,
            d: p.distance,
        }
    }
}

/// Result of the per-ray test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosestPointCheck {
    /// Tolerance (m): a point beats a ray when it is closer by more than this.
    pub tol: f64,
    /// Rows checked.
    pub checked: usize,
    /// Points they were checked against.
    pub against: usize,
    /// Rows beaten by some point (c_i < −tol).
    pub violations: usize,
    /// min_i c_i (m): ≥ −tol when every row holds; its negative is the worst excess.
    pub worst: f64,
    /// The row of `worst`.
    pub worst_row: Option<usize>,
    /// The beaten rows (at most 50, worst first).
    pub violating_rows: Vec<usize>,
    /// Their parent rays, sorted, without repeats (at most 50).
    pub violating_rays: Vec<usize>,
}

impl ClosestPointCheck {
    /// True when no row is beaten.
    pub fn passes(&self) -> bool {
        self.violations == 0
    }

    /// The summary against `tol` (m) of the margins of `promises`
    /// ([`closest_point_margins`], one per promise) over a cloud of `against` points.
    fn from_margins(
        promises: &[Promise],
        margins: &[f64],
        against: usize,
        tol: f64,
    ) -> ClosestPointCheck {
        debug_assert_eq!(promises.len(), margins.len(), "one margin per promise");
        let mut beaten: Vec<(f64, usize, usize)> = Vec::new();
        let mut worst = f64::INFINITY;
        let mut worst_row = None;
        for (p, &c) in promises.iter().zip(margins) {
            if c < worst {
                worst = c;
                worst_row = Some(p.row);
            }
            if c < -tol {
                beaten.push((c, p.row, p.ray));
            }
        }
        beaten.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut rays: Vec<usize> = beaten.iter().map(|b| b.2).collect();
        rays.sort_unstable();
        rays.dedup();
        rays.truncate(MAX_LISTED);
        ClosestPointCheck {
            tol,
            checked: promises.len(),
            against,
            violations: beaten.len(),
            worst: if promises.is_empty() { 0.0 } else { worst },
            worst_row,
            violating_rows: beaten.iter().take(MAX_LISTED).map(|b| b.1).collect(),
            violating_rays: rays,
        }
    }
}

/// c_i = min over `cloud` of ‖w − v_i‖ − d_i for each promise, in the promises' order: the
/// margin by which row i holds (negative when some cloud point is closer to its target than
/// its boundary point). Non-finite cloud points are ignored; an empty cloud gives +∞.
pub fn closest_point_margins(promises: &[Promise], cloud: &[Vector3<f64>]) -> Vec<f64> {
    margins_against(promises, &finite_points(cloud))
}

/// c_i = min over `cloud` of ‖w − v_i‖ − d_i for every promise
/// ([`closest_point_margins`]), and the summary against `tol` (m). Non-finite cloud points
/// are ignored.
pub fn closest_point_check(
    promises: &[Promise],
    cloud: &[Vector3<f64>],
    tol: f64,
) -> ClosestPointCheck {
    closest_point_check_with_margins(promises, cloud, tol).0
}

/// [`closest_point_check`] and the margins it summarizes ([`closest_point_margins`]), from
/// one pass over the cloud.
pub fn closest_point_check_with_margins(
    promises: &[Promise],
    cloud: &[Vector3<f64>],
    tol: f64,
) -> (ClosestPointCheck, Vec<f64>) {
    let cloud = finite_points(cloud);
    let margins = margins_against(promises, &cloud);
    let check = ClosestPointCheck::from_margins(promises, &margins, cloud.len(), tol);
    (check, margins)
}

/// The points of `cloud` whose coordinates are all finite.
fn finite_points(cloud: &[Vector3<f64>]) -> Vec<&Vector3<f64>> {
    cloud
        .iter()
        .filter(|w| w.iter().all(|c| c.is_finite()))
        .collect()
}

/// The margin of each promise against `cloud` (finite points).
fn margins_against(promises: &[Promise], cloud: &[&Vector3<f64>]) -> Vec<f64> {
    promises
        .iter()
        .map(|p| {
            let nearest = cloud
                .iter()
                .map(|w| (*w - p.v).norm_squared())
                .fold(f64::INFINITY, f64::min)
                .sqrt();
            nearest - p.d
        })
        .collect()
}

/// The promises of a boundary file's rows: every row labelled `boundary` or `interior`
/// (rays and gap points), d = ‖p − v‖ recomputed from its columns. The file needs `vx,vy,vz`.
pub fn promises_from_csv(rows: &[CsvPoint]) -> Result<Vec<Promise>> {
    rows.iter()
        .filter(|r| r.usable && (r.label == "boundary" || r.label == "interior"))
        .map(|r| {
            let v = r.v.ok_or_else(|| {
                Error::InvalidArgument(
                    "the boundary file has no vx,vy,vz columns: the per-ray test needs each ray's target"
                        .into(),
                )
            })?;
            Ok(Promise {
                row: r.index,
                ray: r.parent.unwrap_or(r.index),
                v,
                d: (r.p - v).norm(),
            })
        })
        .collect()
}

/// The usable points of a cloud file (converged forward points, or solved boundary points).
pub fn cloud_from_csv(rows: &[CsvPoint]) -> Vec<Vector3<f64>> {
    rows.iter().filter(|r| r.usable).map(|r| r.p).collect()
}

/// The per-ray test of `boundary` (a `boundary.csv`) against `cloud` (a `forward.csv`, another
/// boundary, or any CSV with `px,py,pz`), tolerance `tol` (m): what `softreach verify` runs.
pub fn verify_files(boundary: &Path, cloud: &Path, tol: f64) -> Result<ClosestPointCheck> {
    verify_files_all(boundary, &[cloud], tol)
}

/// The promises of a `boundary.csv` file: its `boundary` and `interior` rows
/// ([`promises_from_csv`]); an error names the file when it has none or lacks the targets.
pub fn promises_from_file(boundary: &Path) -> Result<Vec<Promise>> {
    let promises = promises_from_csv(&read_csv(boundary)?)
        .map_err(|e| Error::InvalidArgument(format!("{}: {e}", boundary.display())))?;
    if promises.is_empty() {
        return Err(Error::InvalidArgument(format!(
            "{}: no boundary or interior rows to check",
            boundary.display()
        )));
    }
    Ok(promises)
}

/// The usable points of a cloud file ([`cloud_from_csv`]) with finite coordinates; an error
/// names the file when it has none.
pub fn cloud_from_file(cloud: &Path) -> Result<Vec<Vector3<f64>>> {
    let mut points = cloud_from_csv(&read_csv(cloud)?);
    points.retain(|w| w.iter().all(|c| c.is_finite()));
    if points.is_empty() {
        return Err(Error::InvalidArgument(format!(
            "{}: no converged points",
            cloud.display()
        )));
    }
    Ok(points)
}

/// The per-ray test of `boundary` against the union of the points of `clouds` (each a
/// `forward.csv`, another boundary, or any CSV with `px,py,pz`), tolerance `tol` (m): what
/// `softreach verify BOUNDARY CLOUD...` runs. Every cloud file must have usable points (an
/// empty one is an error that names it, most likely a failed or wrong run).
pub fn verify_files_all<P: AsRef<Path>>(
    boundary: &Path,
    clouds: &[P],
    tol: f64,
) -> Result<ClosestPointCheck> {
    let promises = promises_from_file(boundary)?;
    if clouds.is_empty() {
        return Err(Error::InvalidArgument(
            "no cloud to check the boundary against".into(),
        ));
    }
    let mut points = Vec::new();
    for c in clouds {
        points.extend(cloud_from_file(c.as_ref())?);
    }
    Ok(closest_point_check(&promises, &points, tol))
}

/// The `summary.json` beside a result file (`None` when there is none or it is not JSON, as
/// for a hand-made CSV).
pub(crate) fn summary_beside(file: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(file.with_file_name("summary.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// The model a result file came from, as the `summary.json` beside it describes it: the
/// mesh's size, the actuators' kinds, names and ranges, the model's fingerprint when the
/// summary has one (`mesh.model`, [`FeModel::fingerprint`]), and a line naming it.
///
/// [`FeModel::fingerprint`]: crate::fem::model::FeModel::fingerprint
fn model_of(file: &Path) -> Option<(serde_json::Value, Option<String>, String)> {
    let js = summary_beside(file)?;
    let mesh = js.get("mesh")?;
    let key = mesh_key(mesh);
    let fingerprint = mesh
        .get("model")
        .and_then(|v| v.as_str())
        .map(str::to_string);
    let actuators = mesh
        .get("inputs")
        .and_then(|v| v.as_array())
        .map_or(0, |a| a.len());
    let text = format!(
        "{} ({} free dofs, {actuators} actuators{})",
        js.get("scenario")
            .and_then(|v| v.as_str())
            .unwrap_or("an unnamed scenario"),
        mesh.get("free_dofs").map_or("?".into(), |v| v.to_string()),
        fingerprint
            .as_deref()
            .map_or(String::new(), |f| format!(", model {f}")),
    );
    Some((key, fingerprint, text))
}

/// What two summaries' `mesh` entries ([`MeshSize`](crate::statics::model::MeshSize) as
/// JSON) must share to describe one mesh: its size and its actuators' kinds, names and ranges.
fn mesh_key(mesh: &serde_json::Value) -> serde_json::Value {
    serde_json::json!({
        "nodes": mesh.get("nodes"),
        "tets": mesh.get("tets"),
        "free_dofs": mesh.get("free_dofs"),
        "inputs": mesh.get("inputs"),
    })
}

/// Whether a boundary file and a cloud file come from different models: `Some` with a line
/// naming each (scenario, free DOFs, actuators, model fingerprint) when the `summary.json`
/// files beside them describe different meshes or actuators, or, when both record the
/// model's fingerprint ([`FeModel::fingerprint`]), different models of one mesh (another
/// material, supports, loads or actuator geometry); `None` when they agree or either has no
/// summary.
///
/// Checking one robot's boundary against another's cloud can be deliberate (one workspace
/// inside another), so `verify` says this and checks anyway: the test compares tip positions
/// only. Summaries written before the fingerprint was recorded are compared by mesh and
/// actuators alone.
///
/// [`FeModel::fingerprint`]: crate::fem::model::FeModel::fingerprint
pub fn models_differ(boundary: &Path, cloud: &Path) -> Option<(String, String)> {
    let (a, fa, ta) = model_of(boundary)?;
    let (b, fb, tb) = model_of(cloud)?;
    let other_model = matches!((&fa, &fb), (Some(x), Some(y)) if x != y);
    (a != b || other_model).then_some((ta, tb))
}

/// Whether a result file comes from another model than `model`: `Some` with a line naming
/// the file's model when the `summary.json` beside it describes another mesh size or
/// actuators than `model`'s, or records another fingerprint; `None` when they agree or the
/// file has no summary (a hand-made CSV).
pub fn differs_from_model(file: &Path, model: &crate::statics::Model) -> Option<String> {
    let (key, fingerprint, text) = model_of(file)?;
    let size = crate::statics::model::mesh_size(model);
    let mine = mesh_key(&serde_json::to_value(&size).ok()?);
    let other_model = fingerprint.is_some_and(|f| f != size.model);
    (key != mine || other_model).then_some(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_closer_point_beats_a_promise() {
        let promise = |row, x: f64, d| Promise {
            row,
            ray: row,
            v: Vector3::new(x, 0.0, 0.0),
            d,
        };
        let cloud = vec![Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0)];
        // Row 0: target at 3, claims 2 (true: the point at 1). Row 1: target at −2, claims 3
        // but the origin is 2 away: beaten by 1.
        let c = closest_point_check(&[promise(0, 3.0, 2.0), promise(1, -2.0, 3.0)], &cloud, 1e-9);
        assert_eq!((c.checked, c.against, c.violations), (2, 2, 1));
        assert!((c.worst + 1.0).abs() < 1e-12 && c.worst_row == Some(1));
        assert_eq!(c.violating_rows, vec![1]);
        assert!(!c.passes());
        let c = closest_point_check(&[promise(0, 3.0, 2.0)], &cloud, 1e-9);
        assert!(c.passes() && c.worst.abs() < 1e-12);
    }
}
