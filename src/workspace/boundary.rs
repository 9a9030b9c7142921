//! Boundary point sets: the rows of `boundary.csv`, reading them back, and comparing two sets
//! (regression comparison).

use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use nalgebra::Vector3;
use serde::{Serialize, Serializer};
use std::path::Path;

use crate::nlp::solver::Outcome;

/// What produced a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PointKind {
    /// A radiating point of the sweep (eq. 5).
    Ray,
    /// A gap-filling point between two distant boundary points (eq. 4).
    Gap,
}

/// What a point is, once solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PointLabel {
    /// On the exterior boundary: the closest reachable point to an exterior v.
    Boundary,
    /// The target was reachable (distance ≈ 0): the point lies inside the workspace, it is not
    /// a boundary point.
    Interior,
    /// The optimizer failed; the row keeps its last iterate for diagnosis.
    Failed,
    /// The solution passes through the robot's own body, and the scenario leaves such
    /// equilibria out of the workspace (`[solver] self_contact = "exclude"`): the row keeps
    /// it for diagnosis, but it is no boundary point.
    Excluded,
}

/// Which start produced a row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PointStart {
    /// Warm-started from the neighbouring solution (`warm`).
    Warm,
    /// From the solver's cold start (`cold`).
    Cold,
    /// The warm start failed; this is the cold retry (`cold-retry`).
    ColdRetry,
    /// Re-solved from a seed of the forward method, which won (`seed`).
    Seed,
    /// Re-solved by the neighbour pass from a better neighbour (`neighbour`).
    Neighbour,
    /// Copied from its mirror-image row (`mirror`).
    Mirror,
    /// A gap point repeated from an earlier gap's solution (`copy`).
    Copy,
    /// Not solved: another shard's ray (`none`).
    NotSolved,
}

const STARTS: [(PointStart, &str); 8] = [
    (PointStart::Warm, "warm"),
    (PointStart::Cold, "cold"),
    (PointStart::ColdRetry, "cold-retry"),
    (PointStart::Seed, "seed"),
    (PointStart::Neighbour, "neighbour"),
    (PointStart::Mirror, "mirror"),
    (PointStart::Copy, "copy"),
    (PointStart::NotSolved, "none"),
];

impl PointStart {
    /// Every start.
    pub fn all() -> impl Iterator<Item = PointStart> {
        STARTS.iter().map(|&(s, _)| s)
    }

    /// CSV name.
    pub fn as_str(self) -> &'static str {
        STARTS
            .iter()
            .find(|&&(s, _)| s == self)
            .map_or("none", |&(_, w)| w)
    }

    /// The start named `word` by [`as_str`](Self::as_str); None for any other text.
    pub fn from_name(word: &str) -> Option<PointStart> {
        STARTS.iter().find(|&&(_, w)| w == word).map(|&(s, _)| s)
    }
}

impl std::fmt::Display for PointStart {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Serialize for PointStart {
    fn serialize<Z: Serializer>(&self, s: Z) -> std::result::Result<Z::Ok, Z::Error> {
        s.serialize_str(self.as_str())
    }
}

/// The `status` word of a row: the outcome's ([`Outcome::as_str`]), `skipped` for a row not
/// solved here (another shard's ray).
pub fn status_word(status: Option<Outcome>) -> &'static str {
    status.map_or(SKIPPED, Outcome::as_str)
}

/// The `status` of a row that was not solved: another shard's ray.
pub const SKIPPED: &str = "skipped";

fn serialize_status<Z: Serializer>(
    status: &Option<Outcome>,
    s: Z,
) -> std::result::Result<Z::Ok, Z::Error> {
    s.serialize_str(status_word(*status))
}

impl PointKind {
    /// CSV name.
    pub fn as_str(self) -> &'static str {
        match self {
            PointKind::Ray => "ray",
            PointKind::Gap => "gap",
        }
    }
}

impl PointLabel {
    /// CSV name.
    pub fn as_str(self) -> &'static str {
        match self {
            PointLabel::Boundary => "boundary",
            PointLabel::Interior => "interior",
            PointLabel::Failed => "failed",
            PointLabel::Excluded => "excluded",
        }
    }
}

/// One row of `boundary.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundaryPoint {
    /// Row index (rays first in visiting order, then gap points).
    pub index: usize,
    /// Ray or gap point.
    pub kind: PointKind,
    /// Boundary, interior or failed.
    pub label: PointLabel,
    /// For rays: the ray index; for gap points: the index of the ray that closes the gap.
    pub parent: usize,
    /// θ_z of the ray (rad); for gap points, the parent's.
    pub theta_z: f64,
    /// θ_x of the ray (rad); for gap points, the parent's.
    pub theta_x: f64,
    /// The radiating (target) point v (m).
    pub v: Vector3<f64>,
    /// The effector position p_E at the solution (m).
    pub p: Vector3<f64>,
    /// Tensions at the solution (N).
    pub u: Vec<f64>,
    /// ‖p_E − v‖ (m).
    pub distance: f64,
    /// How the solve ended; None for a row not solved here (another shard's ray, written
    /// [`SKIPPED`]).
    #[serde(serialize_with = "serialize_status")]
    pub status: Option<Outcome>,
    /// Optimizer iterations.
    pub iterations: usize,
    /// Relative equilibrium residual at the solution.
    pub residual: f64,
    /// Wall time of the solve (s).
    pub wall_seconds: f64,
    /// Which start produced the result.
    pub start: PointStart,
    /// The body passes through itself at this point's equilibrium, or the effector has
    /// entered it ([`crate::mesh::contact`]): the model has no contact forces, so the point is
    /// unphysical. False for failed rows, and for rows of a driver that was given no model
    /// ([`BoundaryDriver::with_polish`](crate::workspace::driver::BoundaryDriver::with_polish)
    /// gives it one).
    pub self_contact: bool,
}

/// The last column of [`csv_header`]; files written before it existed lack it, and
/// [`read_points`] reads them as free of self-contact.
pub const SELF_CONTACT_COLUMN: &str = "self_contact";

/// CSV header for `n_u` tensions.
pub fn csv_header(n_u: usize) -> String {
    let mut h = String::from("index,kind,label,parent,theta_z,theta_x,vx,vy,vz,px,py,pz");
    for k in 1..=n_u {
        h.push_str(&format!(",u{k}"));
    }
    h.push_str(",distance,status,iterations,residual,wall_seconds,start,");
    h.push_str(SELF_CONTACT_COLUMN);
    h
}

impl BoundaryPoint {
    /// The CSV row (full precision).
    pub fn csv_row(&self) -> String {
        let mut s = format!(
            "{},{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
            self.index,
            self.kind.as_str(),
            self.label.as_str(),
            self.parent,
            self.theta_z,
            self.theta_x,
            self.v.x,
            self.v.y,
            self.v.z,
            self.p.x,
            self.p.y,
            self.p.z
        );
        for u in &self.u {
            s.push_str(&format!(",{u:e}"));
        }
        s.push_str(&format!(
            ",{:e},{},{},{:e},{:e},{},{}",
            self.distance,
            status_word(self.status),
            self.iterations,
            self.residual,
            self.wall_seconds,
            self.start.as_str(),
            u8::from(self.self_contact)
        ));
        s
    }
}

/// Write points to `path` atomically (header + one row per point).
pub fn write_csv(path: &Path, points: &[BoundaryPoint], n_u: usize) -> Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "{}", csv_header(n_u))?;
        for p in points {
            writeln!(w, "{}", p.csv_row())?;
        }
        Ok(())
    })
}

/// A point read back from a boundary CSV (only what comparison needs).
#[derive(Debug, Clone, PartialEq)]
pub struct CsvPoint {
    /// Row index.
    pub index: usize,
    /// `ray` or `gap`.
    pub kind: String,
    /// `boundary`, `interior` or `failed`.
    pub label: String,
    /// Effector position (m).
    pub p: Vector3<f64>,
    /// The target v (m), when the file has `vx,vy,vz` (a boundary file).
    pub v: Option<Vector3<f64>>,
    /// The parent ray, when the file has a `parent` column.
    pub parent: Option<usize>,
    /// Whether the point is a solution: not labelled `failed` and not `converged = false`.
    pub usable: bool,
}

/// Read `px,py,pz` (and index, kind, label, parent, `vx,vy,vz` and `converged` when present)
/// from a CSV with a header row: a `boundary.csv`, a `forward.csv` or any point list. Errors
/// name the file, line and column.
pub fn read_csv(path: &Path) -> Result<Vec<CsvPoint>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |line: usize, msg: String| Error::MeshParse {
        location: crate::error::Location::new(Some(path.to_path_buf()), Some(line), None),
        message: msg,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(bad(
            1,
            "empty file: expected a header row with px,py,pz".into(),
        ));
    };
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let find = |name: &str| cols.iter().position(|c| *c == name);
    let (Some(ix), Some(iy), Some(iz)) = (find("px"), find("py"), find("pz")) else {
        return Err(bad(
            1,
            format!("header has no px,py,pz columns: `{header}`"),
        ));
    };
    let (i_index, i_kind, i_label) = (find("index"), find("kind"), find("label"));
    let i_v = match (find("vx"), find("vy"), find("vz")) {
        (Some(a), Some(b), Some(c)) => Some((a, b, c)),
        _ => None,
    };
    let (i_parent, i_converged) = (find("parent"), find("converged"));
    // A forward cloud's points left out of the workspace (`[solver] self_contact = "exclude"`).
    let i_excluded = find("excluded");
    let mut out = Vec::new();
    for (n, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != cols.len() {
            return Err(bad(
                n + 1,
                format!("expected {} fields, found {}", cols.len(), f.len()),
            ));
        }
        let num = |i: usize| -> Result<f64> {
            f[i].parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    bad(
                        n + 1,
                        format!(
                            "column {} (`{}`): `{}` is not a finite number",
                            i + 1,
                            cols[i],
                            f[i]
                        ),
                    )
                })
        };
        let index = match i_index {
            Some(i) => f[i].parse::<usize>().map_err(|_| {
                bad(
                    n + 1,
                    format!("column {} (`index`): `{}` is not an index", i + 1, f[i]),
                )
            })?,
            None => out.len(),
        };
        let label = i_label.map_or("boundary", |i| f[i]).to_string();
        let converged = i_converged.is_none_or(|i| f[i] == "true");
        let excluded = i_excluded.is_some_and(|i| matches!(f[i], "true" | "1"));
        // A failed point may have no finite position: it is kept, not a solution; an excluded
        // one is not a workspace point.
        let usable = converged && !excluded && label != "failed" && label != "excluded";
        let p = if usable {
            Vector3::new(num(ix)?, num(iy)?, num(iz)?)
        } else {
            Vector3::from_fn(|k, _| f[[ix, iy, iz][k]].parse().unwrap_or(f64::NAN))
        };
        let v = match i_v {
            Some((a, b, c)) => Some(Vector3::new(num(a)?, num(b)?, num(c)?)),
            None => None,
        };
        let parent = match i_parent {
            Some(i) => Some(f[i].parse::<usize>().map_err(|_| {
                bad(
                    n + 1,
                    format!("column {} (`parent`): `{}` is not an index", i + 1, f[i]),
                )
            })?),
            None => None,
        };
        out.push(CsvPoint {
            index,
            kind: i_kind.map_or("ray", |i| f[i]).to_string(),
            label,
            p,
            v,
            parent,
            usable,
        });
    }
    if out.is_empty() {
        return Err(bad(2, "no data rows".into()));
    }
    Ok(out)
}

/// Read every column of a `boundary.csv` written by [`write_csv`] back into points (for
/// resuming an interrupted run). `n_u` must match the file's `u1..un` columns. Errors name the
/// file and line.
pub fn read_points(path: &Path, n_u: usize) -> Result<Vec<BoundaryPoint>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |line: usize, msg: String| Error::MeshParse {
        location: crate::error::Location::new(Some(path.to_path_buf()), Some(line), None),
        message: msg,
    };
    let mut lines = text.lines().enumerate();
    let header = csv_header(n_u);
    let legacy = header
        .strip_suffix(SELF_CONTACT_COLUMN)
        .and_then(|h| h.strip_suffix(','))
        .expect("the header ends with the self-contact column");
    let with_contact = match lines.next() {
        Some((_, h)) if h.trim() == header => true,
        Some((_, h)) if h.trim() == legacy => false,
        Some((_, h)) => {
            return Err(bad(
                1,
                format!(
                    "header `{}` is not that of a boundary.csv with {n_u} actuators (`{}`)",
                    h.trim(),
                    csv_header(n_u)
                ),
            ));
        }
        None => return Err(bad(1, "empty file".into())),
    };
    let mut out = Vec::new();
    for (n, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let want = 12 + n_u + 6 + usize::from(with_contact);
        if f.len() != want {
            return Err(bad(
                n + 1,
                format!("expected {want} fields, found {}", f.len()),
            ));
        }
        let num = |i: usize| -> Result<f64> {
            f[i].parse::<f64>().map_err(|_| {
                bad(
                    n + 1,
                    format!("field {}: `{}` is not a number", i + 1, f[i]),
                )
            })
        };
        let int = |i: usize| -> Result<usize> {
            f[i].parse::<usize>()
                .map_err(|_| bad(n + 1, format!("field {}: `{}` is not a count", i + 1, f[i])))
        };
        let kind = match f[1] {
            "ray" => PointKind::Ray,
            "gap" => PointKind::Gap,
            k => return Err(bad(n + 1, format!("unknown kind `{k}`"))),
        };
        let label = match f[2] {
            "boundary" => PointLabel::Boundary,
            "interior" => PointLabel::Interior,
            "failed" => PointLabel::Failed,
            "excluded" => PointLabel::Excluded,
            l => return Err(bad(n + 1, format!("unknown label `{l}`"))),
        };
        let o = 12 + n_u;
        out.push(BoundaryPoint {
            index: int(0)?,
            kind,
            label,
            parent: int(3)?,
            theta_z: num(4)?,
            theta_x: num(5)?,
            v: Vector3::new(num(6)?, num(7)?, num(8)?),
            p: Vector3::new(num(9)?, num(10)?, num(11)?),
            u: (0..n_u).map(|k| num(12 + k)).collect::<Result<_>>()?,
            distance: num(o)?,
            status: match f[o + 1] {
                SKIPPED => None,
                w => Some(
                    Outcome::from_name(w)
                        .ok_or_else(|| bad(n + 1, format!("unknown status `{w}`")))?,
                ),
            },
            iterations: int(o + 2)?,
            residual: num(o + 3)?,
            wall_seconds: num(o + 4)?,
            start: PointStart::from_name(f[o + 5])
                .ok_or_else(|| bad(n + 1, format!("unknown start `{}`", f[o + 5])))?,
            self_contact: match (with_contact, f.get(o + 6).copied()) {
                (false, _) => false,
                (true, Some("0")) => false,
                (true, Some("1")) => true,
                (true, v) => {
                    return Err(bad(
                        n + 1,
                        format!(
                            "field {}: self_contact `{}` is not 0 or 1",
                            o + 7,
                            v.unwrap_or("")
                        ),
                    ));
                }
            },
        });
    }
    Ok(out)
}

/// Read a `boundary.csv` written by [`write_csv`] for any number of tendons: the number is
/// taken from the header's `u1..un` columns. Returns the points and that number.
pub fn read_boundary(path: &Path) -> Result<(Vec<BoundaryPoint>, usize)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let header = text.lines().next().unwrap_or("");
    let n_u = header
        .split(',')
        .filter(|c| {
            let c = c.trim();
            c.len() > 1 && c.starts_with('u') && c[1..].chars().all(|d| d.is_ascii_digit())
        })
        .count();
    Ok((read_points(path, n_u)?, n_u))
}

/// Distances between two boundary point sets.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Boundary points in A and in B.
    pub n_a: usize,
    /// Boundary points in B.
    pub n_b: usize,
    /// max over A of the distance to the nearest point of B (m).
    pub a_to_b_max: f64,
    /// max over B of the distance to the nearest point of A (m).
    pub b_to_a_max: f64,
    /// Symmetric Hausdorff distance, the larger of the two (m).
    pub hausdorff: f64,
    /// Mean nearest distance, averaged over both directions (m).
    pub mean_nearest: f64,
    /// Rows present in both files with the same index and kind: max ‖p_A − p_B‖ (m).
    pub per_row_max: f64,
    /// Index of the row with the largest per-row deviation.
    pub per_row_worst: Option<usize>,
    /// Number of rows matched by index.
    pub matched_rows: usize,
}

/// Compare the `boundary`-labelled points of two sets.
pub fn compare(a: &[CsvPoint], b: &[CsvPoint]) -> Result<Comparison> {
    let pa: Vec<&CsvPoint> = a.iter().filter(|p| p.label == "boundary").collect();
    let pb: Vec<&CsvPoint> = b.iter().filter(|p| p.label == "boundary").collect();
    if pa.is_empty() || pb.is_empty() {
        return Err(Error::InvalidArgument(
            "a file has no points labelled `boundary` to compare".into(),
        ));
    }
    let nearest = |p: &Vector3<f64>, set: &[&CsvPoint]| {
        set.iter()
            .map(|q| (q.p - p).norm())
            .fold(f64::INFINITY, f64::min)
    };
    let da: Vec<f64> = pa.iter().map(|p| nearest(&p.p, &pb)).collect();
    let db: Vec<f64> = pb.iter().map(|p| nearest(&p.p, &pa)).collect();
    let max = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
    let mean = (da.iter().sum::<f64>() + db.iter().sum::<f64>()) / (da.len() + db.len()) as f64;
    let mut per_row_max = 0.0;
    let mut worst = None;
    let mut matched = 0;
    for p in &pa {
        if let Some(q) = pb.iter().find(|q| q.index == p.index && q.kind == p.kind) {
            matched += 1;
            let d = (q.p - p.p).norm();
            if d >= per_row_max {
                per_row_max = d;
                worst = Some(p.index);
            }
        }
    }
    Ok(Comparison {
        n_a: pa.len(),
        n_b: pb.len(),
        a_to_b_max: max(&da),
        b_to_a_max: max(&db),
        hausdorff: max(&da).max(max(&db)),
        mean_nearest: mean,
        per_row_max,
        per_row_worst: worst,
        matched_rows: matched,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(index: usize, p: [f64; 3]) -> CsvPoint {
        CsvPoint {
            index,
            kind: "ray".into(),
            label: "boundary".into(),
            p: Vector3::from(p),
            v: None,
            parent: None,
            usable: true,
        }
    }

    #[test]
    fn hausdorff_of_shifted_sets() {
        let a = vec![pt(0, [0.0, 0.0, 0.0]), pt(1, [1.0, 0.0, 0.0])];
        let mut b = vec![pt(0, [0.0, 0.1, 0.0]), pt(1, [1.0, 0.1, 0.0])];
        let c = compare(&a, &b).unwrap();
        assert!((c.hausdorff - 0.1).abs() < 1e-12 && (c.mean_nearest - 0.1).abs() < 1e-12);
        assert_eq!(c.matched_rows, 2);
        b.push(pt(2, [3.0, 0.0, 0.0]));
        let c = compare(&a, &b).unwrap();
        assert!((c.b_to_a_max - 2.0).abs() < 1e-12 && (c.a_to_b_max - 0.1).abs() < 1e-12);
        assert!((c.hausdorff - 2.0).abs() < 1e-12);
    }

    #[test]
    fn csv_round_trip_and_errors() {
        let dir = std::env::temp_dir().join(format!("softreach-bcsv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = BoundaryPoint {
            index: 0,
            kind: PointKind::Ray,
            label: PointLabel::Boundary,
            parent: 0,
            theta_z: 0.1,
            theta_x: 0.2,
            v: Vector3::new(1.0, 2.0, 3.0),
            p: Vector3::new(0.1, 0.2, 0.3),
            u: vec![1.0, 2.0],
            distance: 3.0,
            status: Some(Outcome::Converged),
            iterations: 7,
            residual: 1e-9,
            wall_seconds: 0.5,
            start: PointStart::Warm,
            self_contact: true,
        };
        let f = dir.join("b.csv");
        write_csv(&f, std::slice::from_ref(&p), 2).unwrap();
        // Every column back, the self-contact flag included.
        assert_eq!(read_points(&f, 2).unwrap(), vec![p.clone()]);
        // A file from before the self-contact column reads as free of self-contact.
        let text = std::fs::read_to_string(&f).unwrap();
        let old: String = text
            .lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
            .collect();
        let g = dir.join("old.csv");
        std::fs::write(&g, &old).unwrap();
        let back = read_points(&g, 2).unwrap();
        assert!(!back[0].self_contact && back[0].start == PointStart::Warm);
        // A flag that is neither 0 nor 1 is refused, naming the line.
        std::fs::write(&g, text.replace(",warm,1", ",warm,yes")).unwrap();
        let e = read_points(&g, 2).unwrap_err().to_string();
        assert!(e.contains(":2") && e.contains("self_contact `yes`"), "{e}");
        let back = read_csv(&f).unwrap();
        let mut want = pt(0, [0.1, 0.2, 0.3]);
        want.v = Some(Vector3::new(1.0, 2.0, 3.0));
        want.parent = Some(0);
        assert_eq!(back, vec![want]);
        std::fs::write(&f, "px,py,pz\n1,2\n").unwrap();
        let e = read_csv(&f).unwrap_err().to_string();
        assert!(e.contains(":2") && e.contains("expected 3 fields"), "{e}");
        std::fs::write(&f, "px,py,pz\n1,2,zz\n").unwrap();
        let e = read_csv(&f).unwrap_err().to_string();
        assert!(e.contains("`pz`") && e.contains("zz"), "{e}");
        std::fs::write(&f, "a,b\n1,2\n").unwrap();
        assert!(read_csv(&f).unwrap_err().to_string().contains("px,py,pz"));
        std::fs::remove_dir_all(dir).ok();
    }
}
