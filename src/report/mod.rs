//! The paper's validation (Section VI): the optimization boundary against the forward cloud,
//! and its figures. This layer sits above both methods: it reads the boundary
//! ([`crate::workspace`]) and the cloud ([`crate::forward`]), which do not import each other
//! or it. [`pipeline`] runs `softreach report` end to end.
//!
//! - Enclosure: for every ray direction `d` the boundary reaches at least as far as the cloud,
//!   `h_B(d) ≥ h_F(d) − slack(d) − tol`, with the support functions `h_S(d) = max_{p∈S} d·p`
//!   over the `boundary`-labelled points and the converged cloud points. The slack is what the
//!   ray problem allows: ray `d` gives the closest point `p_d` of the workspace to
//!   `v = c + R d`, and any workspace point `w` farther along `d` satisfies
//!   `d·(w − p_d) ≤ (‖w − c‖² − ‖p_d − c‖²) / (2R)` (expand `‖w − v‖² ≥ ‖p_d − v‖²`), so
//!   `slack(d) = max(0, ‖w* − c‖² − ‖p_d − c‖²) / (2R)` with `w*` the cloud's extreme point
//!   along `d`. The plain worst `h_F − h_B` is reported too.
//! - The exact per-ray test: ray i promises p_i = argmin ‖p − v_i‖ over the workspace, so no
//!   cloud point may be closer to v_i than p_i, by more than tol
//!   ([`crate::workspace::certificate`]); the count of beaten rows and the worst excess.
//!   Stronger than the enclosure, which compares support functions of whole point sets.
//! - Distance from each boundary point to the nearest cloud point (every boundary point is
//!   reachable, so a fine cloud comes close to it): max and mean, next to the cloud's own
//!   resolution (the largest distance between grid neighbours).
//! - Tables I–II: operations and wall time of both methods, measured, or extrapolated from a
//!   measured part as the paper did (marked so).

pub mod pipeline;

use crate::error::{Error, Result};
use crate::forward::ForwardPoint;
use crate::io::atomic::write_atomic;
use crate::workspace::boundary::CsvPoint;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The enclosure check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Enclosure {
    /// Directions checked.
    pub directions: usize,
    /// Numerical tolerance (m).
    pub tol: f64,
    /// Whether the ray problem's slack was used (needs the sphere's centre and radius).
    pub slack_used: bool,
    /// Largest `h_F(d) − h_B(d) − slack(d)` (m); ≤ tol passes. Negative when the boundary
    /// encloses with room to spare everywhere.
    pub worst_violation: f64,
    /// The direction of the worst violation.
    pub worst_direction: [f64; 3],
    /// Largest plain `h_F(d) − h_B(d)` (m).
    pub worst_plain: f64,
    /// Directions where the check fails.
    pub failed_directions: usize,
    /// `worst_violation ≤ tol`.
    pub passed: bool,
}

/// Check that `boundary` encloses `cloud` along every direction of `rays` (unit vectors).
/// `sphere = (c, R)` enables the ray problem's slack; `ray_points[i]` is the boundary point
/// of ray `i` (the slack's `p_d`).
pub fn enclosure(
    boundary: &[Vector3<f64>],
    cloud: &[Vector3<f64>],
    rays: &[(Vector3<f64>, Vector3<f64>)],
    sphere: Option<(Vector3<f64>, f64)>,
    tol: f64,
) -> Result<Enclosure> {
    if boundary.is_empty() || cloud.is_empty() || rays.is_empty() {
        return Err(Error::InvalidArgument(
            "enclosure check needs boundary points, cloud points and ray directions".into(),
        ));
    }
    fn support(set: &[Vector3<f64>], d: &Vector3<f64>) -> (f64, Vector3<f64>) {
        set.iter()
            .map(|p| (d.dot(p), *p))
            .fold(
                (f64::NEG_INFINITY, set[0]),
                |a, b| if b.0 > a.0 { b } else { a },
            )
    }
    let mut e = Enclosure {
        directions: rays.len(),
        tol,
        slack_used: sphere.is_some(),
        worst_violation: f64::NEG_INFINITY,
        worst_direction: [0.0; 3],
        worst_plain: f64::NEG_INFINITY,
        failed_directions: 0,
        passed: true,
    };
    for (d, p_ray) in rays {
        let (hb, _) = support(boundary, d);
        let (hf, w) = support(cloud, d);
        let slack = match sphere {
            Some((c, r)) => {
                ((w - c).norm_squared() - (p_ray - c).norm_squared()).max(0.0) / (2.0 * r)
            }
            None => 0.0,
        };
        let v = hf - hb - slack;
        e.worst_plain = e.worst_plain.max(hf - hb);
        if v > e.worst_violation {
            e.worst_violation = v;
            e.worst_direction = [d.x, d.y, d.z];
        }
        if v > tol {
            e.failed_directions += 1;
        }
    }
    e.passed = e.failed_directions == 0;
    Ok(e)
}

/// Distances from boundary points to the cloud.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Distances {
    /// Boundary points measured.
    pub points: usize,
    /// Largest distance to the nearest cloud point (m).
    pub max: f64,
    /// Mean of those distances (m).
    pub mean: f64,
    /// Row index (in the boundary file) of the farthest point.
    pub worst_index: usize,
}

/// For every boundary point, the distance to the nearest cloud point (brute force: boundary
/// sets are small).
pub fn boundary_to_cloud(
    boundary: &[(usize, Vector3<f64>)],
    cloud: &[Vector3<f64>],
) -> Result<Distances> {
    if boundary.is_empty() || cloud.is_empty() {
        return Err(Error::InvalidArgument(
            "distance check needs boundary points and cloud points".into(),
        ));
    }
    let mut out = Distances {
        points: boundary.len(),
        max: 0.0,
        mean: 0.0,
        worst_index: boundary[0].0,
    };
    for (i, b) in boundary {
        let d2 = cloud
            .iter()
            .map(|p| (p - b).norm_squared())
            .fold(f64::INFINITY, f64::min);
        let d = d2.sqrt();
        out.mean += d;
        if d > out.max {
            out.max = d;
            out.worst_index = *i;
        }
    }
    out.mean /= boundary.len() as f64;
    Ok(out)
}

/// The cloud's resolution on a full `n_d^n_u` grid: the largest and mean distance between
/// tip positions of grid neighbours (one step of one tendon), both converged. None when the
/// points are not a full grid.
pub fn grid_resolution(points: &[ForwardPoint], n_d: usize, n_u: usize) -> Option<(f64, f64)> {
    let total = (0..n_u).try_fold(1usize, |a, _| a.checked_mul(n_d))?;
    if points.len() != total || points.iter().enumerate().any(|(i, p)| p.index != i) {
        return None;
    }
    let (mut max, mut sum, mut n) = (0.0f64, 0.0, 0usize);
    for (i, p) in points.iter().enumerate() {
        let mut stride = 1;
        for _ in 0..n_u {
            let digit = (i / stride) % n_d;
            if digit + 1 < n_d {
                let q = &points[i + stride];
                if p.converged && q.converged {
                    let d = (q.p - p.p).norm();
                    max = max.max(d);
                    sum += d;
                    n += 1;
                }
            }
            stride *= n_d;
        }
    }
    (n > 0).then(|| (max, sum / n as f64))
}

/// Cost of one method for one scenario (a row half of Tables I–II).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodCost {
    /// Operations at the paper's resolution: `100^n_u` solves (forward) or rays + gap solves
    /// (optimization, 864 rays).
    pub operations: f64,
    /// Wall time at that resolution (s), None when not known.
    pub seconds: Option<f64>,
    /// True when `seconds` was extrapolated from `measured_operations`.
    pub extrapolated: bool,
    /// Operations actually run.
    pub measured_operations: usize,
    /// Their wall time (s).
    pub measured_seconds: Option<f64>,
    /// How the numbers were obtained.
    pub note: String,
}

impl MethodCost {
    /// From a measured run of `measured` operations in `seconds`, scaled to `operations`.
    pub fn scaled(operations: f64, measured: usize, seconds: Option<f64>, note: String) -> Self {
        let exact = (operations - measured as f64).abs() < 0.5;
        MethodCost {
            operations,
            seconds: seconds.map(|s| {
                if exact {
                    s
                } else {
                    s * operations / measured.max(1) as f64
                }
            }),
            extrapolated: !exact,
            measured_operations: measured,
            measured_seconds: seconds,
            note,
        }
    }
}

/// The paper's `((forward operations, seconds), (optimization operations, seconds))`.
pub type PaperCost = ((f64, f64), (f64, f64));

/// One row of Tables I–II.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CostRow {
    /// Tendons.
    pub n_u: usize,
    /// Free DOFs of the mesh.
    pub free_dofs: usize,
    /// The forward method at n_d = 100.
    pub forward: MethodCost,
    /// The optimization method at 72 × 12 rays.
    pub optimization: MethodCost,
    /// The paper's (operations, seconds) for this n_u: (forward, optimization).
    pub paper: Option<PaperCost>,
}

/// The paper's Tables I–II: n_u → ((forward ops, s), (optimization ops, s)).
pub fn paper_costs(n_u: usize) -> Option<PaperCost> {
    match n_u {
        2 => Some(((1e4, 1463.0), (864.0, 984.0))),
        3 => Some(((1e6, 1.4e5), (864.0, 1034.0))),
        4 => Some(((1e8, 1.4e7), (864.0, 1039.0))),
        _ => None,
    }
}

/// Everything `report.json` holds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Report {
    /// The scenario file.
    pub scenario: Option<PathBuf>,
    /// The boundary file used.
    pub boundary_file: PathBuf,
    /// The forward file used.
    pub forward_file: PathBuf,
    /// Boundary-labelled points.
    pub boundary_points: usize,
    /// Converged cloud points.
    pub cloud_points: usize,
    /// Failed cloud points.
    pub cloud_failures: usize,
    /// Boundary points labelled failed.
    pub boundary_failures: usize,
    /// Enclosure along the ray directions.
    pub enclosure: Enclosure,
    /// The exact per-ray test against the cloud (None in reports written before it existed).
    #[serde(default)]
    pub closest_point: Option<crate::workspace::certificate::ClosestPointCheck>,
    /// Boundary → cloud distances.
    pub distances: Distances,
    /// Cloud resolution (max, mean neighbour distance, m) when the cloud is a full grid.
    pub cloud_resolution: Option<(f64, f64)>,
    /// Tables I–II for this scenario.
    pub costs: CostRow,
    /// The boundary's surface: volume, area, convex hull of its points, folds (None when the
    /// boundary is not a full n_z × n_x sweep).
    #[serde(default)]
    pub surface: Option<crate::workspace::surface::SurfaceStats>,
    /// Volume of the convex hull of the converged forward cloud (m³; None when it is flat).
    #[serde(default)]
    pub cloud_hull_volume: Option<f64>,
    /// Notes on the inputs: a boundary or cloud file whose `summary.json` describes another
    /// model than the scenario's (another mesh, actuators or model fingerprint). The checks
    /// still run, on tip positions alone.
    #[serde(default)]
    pub notes: Vec<String>,
}

fn fmt_secs(s: Option<f64>, extrapolated: bool) -> String {
    match s {
        Some(s) if extrapolated => format!("≈ {s:.3e} (extrapolated)"),
        Some(s) => format!("{s:.1}"),
        None => "not measured".into(),
    }
}

/// Tables I and II (markdown) for `rows`.
pub fn tables_markdown(rows: &[CostRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "Table I: operations (ours | paper)\n");
    let _ = writeln!(
        s,
        "| n_u | free DOFs | forward | optimization | paper forward | paper optimization |"
    );
    let _ = writeln!(s, "|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let p = r.paper;
        let _ = writeln!(
            s,
            "| {} | {} | {:.0e} | {:.0} | {} | {} |",
            r.n_u,
            r.free_dofs,
            r.forward.operations,
            r.optimization.operations,
            p.map_or("–".into(), |p| format!("{:.0e}", p.0.0)),
            p.map_or("–".into(), |p| format!("{:.0}", p.1.0)),
        );
    }
    let _ = writeln!(s, "\nTable II: wall time in s (ours | paper)\n");
    let _ = writeln!(
        s,
        "| n_u | forward | optimization | paper forward | paper optimization |"
    );
    let _ = writeln!(s, "|---:|---:|---:|---:|---:|");
    for r in rows {
        let p = r.paper;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            r.n_u,
            fmt_secs(r.forward.seconds, r.forward.extrapolated),
            fmt_secs(r.optimization.seconds, r.optimization.extrapolated),
            p.map_or("–".into(), |p| format!("{:.3e}", p.0.1)),
            p.map_or("–".into(), |p| format!("{:.0}", p.1.1)),
        );
    }
    let _ = writeln!(s, "\nHow each number was obtained:\n");
    for r in rows {
        let _ = writeln!(s, "- n_u = {}: forward: {}", r.n_u, r.forward.note);
        let _ = writeln!(
            s,
            "- n_u = {}: optimization: {}",
            r.n_u, r.optimization.note
        );
    }
    s
}

/// Boundary-labelled points `(row index, p)` of a boundary file.
pub fn boundary_points(points: &[CsvPoint]) -> Vec<(usize, Vector3<f64>)> {
    points
        .iter()
        .filter(|p| p.label == "boundary")
        .map(|p| (p.index, p.p))
        .collect()
}

/// Ray rows `(direction, boundary point)` of a boundary CSV: rows of kind `ray` labelled
/// `boundary`, the direction from their `theta_z`, `theta_x` columns.
pub fn read_ray_directions(path: &Path) -> Result<Vec<(Vector3<f64>, Vector3<f64>)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .collect();
    let col = |n: &str| {
        header.iter().position(|c| *c == n).ok_or_else(|| {
            Error::mesh_parse(
                Some(path.to_path_buf()),
                Some(1),
                format!("boundary file has no `{n}` column (needed for the ray directions)"),
            )
        })
    };
    let (iz, ix, ik, il) = (
        col("theta_z")?,
        col("theta_x")?,
        col("kind")?,
        col("label")?,
    );
    let (px, py, pz) = (col("px")?, col("py")?, col("pz")?);
    let mut out = Vec::new();
    for (n, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != header.len() || f[ik] != "ray" || f[il] != "boundary" {
            continue;
        }
        let num = |i: usize| {
            f[i].parse::<f64>().map_err(|_| {
                Error::mesh_parse(
                    Some(path.to_path_buf()),
                    Some(n + 2),
                    format!("`{}` is not a number in column `{}`", f[i], header[i]),
                )
            })
        };
        out.push((
            crate::workspace::rays::direction(num(iz)?, num(ix)?),
            Vector3::new(num(px)?, num(py)?, num(pz)?),
        ));
    }
    Ok(out)
}

/// Write `report.md`, `report.json`, `overlay.png` and `overlay.svg` into `dir`. A plot
/// failure (e.g. no font) is a warning, not an error.
pub fn write_report(
    dir: &Path,
    report: &Report,
    cloud: &[Vector3<f64>],
    boundary: &[Vector3<f64>],
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let title = format!(
        "Forward cloud ({} points, blue) and optimization boundary ({} points, green)",
        cloud.len(),
        boundary.len()
    );
    if let Err(e) = crate::io::plot::overlay_three_view(
        &title,
        cloud,
        boundary,
        Some(&dir.join("overlay.png")),
        Some(&dir.join("overlay.svg")),
    ) {
        log::warn!("overlay plot not written: {e}");
    }
    let json = serde_json::to_string_pretty(report).map_err(|e| {
        Error::internal(
            format!("report.json: {e}"),
            "the report to serialize as JSON",
        )
    })?;
    write_atomic(&dir.join("report.json"), |w| w.write_all(json.as_bytes()))?;
    let md = markdown(report);
    write_atomic(&dir.join("report.md"), |w| w.write_all(md.as_bytes()))
}

fn markdown(r: &Report) -> String {
    let mut s = String::new();
    let name = r
        .scenario
        .as_ref()
        .map_or("(no scenario)".into(), |p| p.display().to_string());
    let _ = writeln!(s, "# Forward method vs optimization boundary: {name}\n");
    let _ = writeln!(
        s,
        "Boundary `{}`: {} boundary points ({} failed). Forward cloud `{}`: {} converged points ({} failed).\n",
        r.boundary_file.display(),
        r.boundary_points,
        r.boundary_failures,
        r.forward_file.display(),
        r.cloud_points,
        r.cloud_failures
    );
    for n in &r.notes {
        let _ = writeln!(s, "**Note:** {n}\n");
    }
    let _ = writeln!(s, "![overlay](overlay.png)\n");
    let e = &r.enclosure;
    let _ = writeln!(s, "## Enclosure\n");
    let _ = writeln!(
        s,
        "Along {} ray directions d: h_B(d) ≥ h_F(d) − slack(d) − tol, tol = {:.1e} m, slack {}.\n",
        e.directions,
        e.tol,
        if e.slack_used {
            "(‖w* − c‖² − ‖p_d − c‖²)/(2R) of the ray problem"
        } else {
            "not used (sphere unknown)"
        }
    );
    let _ = writeln!(
        s,
        "- verdict: **{}** ({} directions fail)\n- worst violation: {:.3e} m along ({:.3}, {:.3}, {:.3})\n- worst plain h_F − h_B: {:.3e} m\n",
        if e.passed {
            "encloses"
        } else {
            "DOES NOT ENCLOSE"
        },
        e.failed_directions,
        e.worst_violation,
        e.worst_direction[0],
        e.worst_direction[1],
        e.worst_direction[2],
        e.worst_plain
    );
    if let Some(c) = &r.closest_point {
        let _ = writeln!(s, "## Per-ray test\n");
        let _ = writeln!(
            s,
            "No cloud point may be closer to a ray's target v_i than its boundary point: min_w ‖w − v_i‖ − d_i ≥ −tol, tol = {:.1e} m.\n",
            c.tol
        );
        let _ = writeln!(
            s,
            "- verdict: **{}** ({} of {} rows beaten)\n- worst excess: {:.3} mm{}\n",
            if c.passes() { "holds" } else { "BEATEN" },
            c.violations,
            c.checked,
            -c.worst.min(0.0) * 1e3,
            c.worst_row
                .filter(|_| !c.passes())
                .map(|r| format!(" (row {r}; rays {:?})", c.violating_rays))
                .unwrap_or_default()
        );
    }
    let d = &r.distances;
    let _ = writeln!(s, "## Boundary points to the cloud\n");
    let _ = writeln!(
        s,
        "- max {:.3e} m (boundary row {}), mean {:.3e} m over {} points",
        d.max, d.worst_index, d.mean, d.points
    );
    if let Some((m, a)) = r.cloud_resolution {
        let _ = writeln!(
            s,
            "- cloud resolution: grid neighbours at most {m:.3e} m apart (mean {a:.3e} m)"
        );
    }
    let _ = writeln!(s, "\n## Volume\n");
    let cm3 =
        |v: Option<f64>| v.map_or("–".into(), |v| format!("{:.3} cm³ ({v:.4e} m³)", v * 1e6));
    match &r.surface {
        Some(su) => {
            let _ = writeln!(
                s,
                "| measure | value |\n|---|---|\n| boundary surface, enclosed volume | {} |\n| boundary surface, area | {:.3} cm² |\n| the surface bent to the outward normals, volume | {} |\n| convex hull of the boundary points | {} |\n| convex hull of the forward cloud | {} |\n| surface volume / boundary hull | {} |\n| folded triangles | {} of {} ({:.1} % of the area) |\n",
                cm3(Some(su.volume)),
                su.area_cm2,
                cm3(Some(su.curved_volume)),
                cm3(su.hull_volume),
                cm3(r.cloud_hull_volume),
                su.convexity.map_or("–".into(), |c| format!("{c:.3}")),
                su.folded_triangles,
                su.triangles,
                100.0 * su.folded_area_fraction
            );
            let _ = writeln!(
                s,
                "The two hulls agree when the boundary finds the cloud's extent; the surface \
                 volume falls below them as much as the workspace is non-convex (folded \
                 triangles mark where the surface turns back on itself)."
            );
        }
        None => {
            let _ = writeln!(
                s,
                "No surface (the boundary is not a full n_z × n_x sweep); convex hull of the \
                 forward cloud: {}.",
                cm3(r.cloud_hull_volume)
            );
        }
    }
    let _ = writeln!(s, "\n## Cost (the paper's Tables I–II)\n");
    s.push_str(&tables_markdown(std::slice::from_ref(&r.costs)));
    s
}

/// Fig. 11 and the combined tables from several `report.json` files: `fig11.png`,
/// `fig11.svg` and `costs.md` in `dir`.
pub fn write_fig11(dir: &Path, reports: &[PathBuf]) -> Result<Vec<CostRow>> {
    let mut rows = Vec::new();
    for p in reports {
        let text = std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?;
        let r: Report = serde_json::from_str(&text).map_err(|e| {
            Error::mesh_parse(
                Some(p.clone()),
                Some(e.line()),
                format!("not a report.json: {e}"),
            )
        })?;
        rows.push(r.costs);
    }
    if rows.is_empty() {
        return Err(Error::InvalidArgument(
            "--combine needs at least one report.json".into(),
        ));
    }
    rows.sort_by_key(|r| r.n_u);
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let series = |f: &dyn Fn(&CostRow) -> &MethodCost| -> (Vec<_>, Vec<_>) {
        let ops = rows
            .iter()
            .map(|r| (r.n_u as f64, f(r).operations, false))
            .collect();
        let secs = rows
            .iter()
            .filter_map(|r| f(r).seconds.map(|s| (r.n_u as f64, s, f(r).extrapolated)))
            .collect();
        (ops, secs)
    };
    let (fo, fs) = series(&|r| &r.forward);
    let (oo, os) = series(&|r| &r.optimization);
    let mut all = vec![
        crate::io::plot::CostSeries {
            name: "forward (ours)",
            color: (40, 90, 220),
            operations: fo,
            seconds: fs,
        },
        crate::io::plot::CostSeries {
            name: "optimization (ours)",
            color: (30, 160, 60),
            operations: oo,
            seconds: os,
        },
    ];
    let paper: Vec<(usize, PaperCost)> = rows
        .iter()
        .filter_map(|r| r.paper.map(|p| (r.n_u, p)))
        .collect();
    if !paper.is_empty() {
        // The paper extrapolated the forward times for n_u >= 3 only.
        let pick = |g: &dyn Fn(&PaperCost) -> (f64, f64), forward: bool| -> (Vec<_>, Vec<_>) {
            let ops = paper
                .iter()
                .map(|(n, p)| (*n as f64, g(p).0, false))
                .collect();
            let secs = paper
                .iter()
                .map(|(n, p)| (*n as f64, g(p).1, forward && *n >= 3))
                .collect();
            (ops, secs)
        };
        let (a, b) = pick(&|p| p.0, true);
        all.push(crate::io::plot::CostSeries {
            name: "forward (paper)",
            color: (150, 170, 230),
            operations: a,
            seconds: b,
        });
        let (a, b) = pick(&|p| p.1, false);
        all.push(crate::io::plot::CostSeries {
            name: "optimization (paper)",
            color: (150, 210, 160),
            operations: a,
            seconds: b,
        });
    }
    if let Err(e) = crate::io::plot::cost_plot(
        "Cost vs number of actuators (hollow: extrapolated)",
        &all,
        Some(&dir.join("fig11.png")),
        Some(&dir.join("fig11.svg")),
    ) {
        log::warn!("fig11 plot not written: {e}");
    }
    let md = format!(
        "# Cost vs number of actuators (the paper's Tables I–II, Fig. 11)\n\n![fig11](fig11.png)\n\n{}",
        tables_markdown(&rows)
    );
    write_atomic(&dir.join("costs.md"), |w| w.write_all(md.as_bytes()))?;
    Ok(rows)
}
