//! Triangle-surface files for other tools: binary STL (MeshLab, Blender, slicers, ParaView) and
//! ASCII PLY with per-vertex and per-face properties (MeshLab, Blender, ParaView). Coordinates
//! are written as given (softreach writes metres; STL has no unit field). Both are written
//! atomically.

use super::atomic::write_atomic;
use crate::error::{Error, Result};
use nalgebra::Vector3;
use std::path::Path;

fn check(points: &[Vector3<f64>], triangles: &[[usize; 3]]) -> Result<()> {
    if let Some(i) = points.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(Error::InvalidArgument(format!(
            "surface vertex {i} has a non-finite coordinate"
        )));
    }
    if let Some((t, v)) = triangles
        .iter()
        .enumerate()
        .find_map(|(t, tri)| tri.iter().find(|&&v| v >= points.len()).map(|&v| (t, v)))
    {
        return Err(Error::InvalidArgument(format!(
            "triangle {t} refers to vertex {v}, but there are only {} vertices",
            points.len()
        )));
    }
    Ok(())
}

/// Write `triangles` (indices into `points`, counter-clockwise seen from outside) as binary
/// STL: an 80-byte header with `title`, the triangle count, and per triangle its unit normal
/// and three corners (`f32`, little-endian).
pub fn write_stl(
    path: &Path,
    title: &str,
    points: &[Vector3<f64>],
    triangles: &[[usize; 3]],
) -> Result<()> {
    check(points, triangles)?;
    let n = u32::try_from(triangles.len())
        .map_err(|_| Error::InvalidArgument("too many triangles for STL".into()))?;
    write_atomic(path, |w| {
        let mut header = [b' '; 80];
        // A header must not start with "solid" (readers would take the file for ASCII STL).
        let text = format!("softreach {title}");
        let text = text.trim_start_matches("solid");
        for (h, b) in header.iter_mut().zip(text.bytes()) {
            *h = b;
        }
        w.write_all(&header)?;
        w.write_all(&n.to_le_bytes())?;
        for t in triangles {
            let (a, b, c) = (points[t[0]], points[t[1]], points[t[2]]);
            let nrm = (b - a).cross(&(c - a));
            let nrm = if nrm.norm() > 0.0 {
                nrm.normalize()
            } else {
                nrm
            };
            for v in [nrm, a, b, c] {
                for x in v.iter() {
                    w.write_all(&(*x as f32).to_le_bytes())?;
                }
            }
            w.write_all(&0u16.to_le_bytes())?;
        }
        Ok(())
    })
}

/// Write an ASCII PLY: vertices `x y z` (double) followed by the named per-vertex scalars
/// `vertex_props` (each of length `points.len()`), faces as `vertex_indices` followed by the
/// named per-face scalars `face_props` (each of length `triangles.len()`). Property names must
/// be plain identifiers.
pub fn write_ply(
    path: &Path,
    comment: &str,
    points: &[Vector3<f64>],
    vertex_props: &[(&str, &[f64])],
    triangles: &[[usize; 3]],
    face_props: &[(&str, &[f64])],
) -> Result<()> {
    check(points, triangles)?;
    for (name, v, n) in vertex_props
        .iter()
        .map(|(a, b)| (a, b, points.len()))
        .chain(face_props.iter().map(|(a, b)| (a, b, triangles.len())))
    {
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(Error::InvalidArgument(format!(
                "PLY property name `{name}` must be a non-empty identifier"
            )));
        }
        if v.len() != n {
            return Err(Error::InvalidArgument(format!(
                "PLY property `{name}` has {} values for {n} elements",
                v.len()
            )));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "PLY property `{name}` has a non-finite value"
            )));
        }
    }
    write_atomic(path, |w| {
        writeln!(w, "ply")?;
        writeln!(w, "format ascii 1.0")?;
        for line in comment.lines() {
            writeln!(w, "comment {line}")?;
        }
        writeln!(w, "element vertex {}", points.len())?;
        for c in ["x", "y", "z"] {
            writeln!(w, "property double {c}")?;
        }
        for (name, _) in vertex_props {
            writeln!(w, "property double {name}")?;
        }
        writeln!(w, "element face {}", triangles.len())?;
        writeln!(w, "property list uchar int vertex_indices")?;
        for (name, _) in face_props {
            writeln!(w, "property double {name}")?;
        }
        writeln!(w, "end_header")?;
        for (i, p) in points.iter().enumerate() {
            write!(w, "{:e} {:e} {:e}", p.x, p.y, p.z)?;
            for (_, v) in vertex_props {
                write!(w, " {:e}", v[i])?;
            }
            writeln!(w)?;
        }
        for (i, t) in triangles.iter().enumerate() {
            write!(w, "3 {} {} {}", t[0], t[1], t[2])?;
            for (_, v) in face_props {
                write!(w, " {}", v[i])?;
            }
            writeln!(w)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra() -> (Vec<Vector3<f64>>, Vec<[usize; 3]>) {
        let p = vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()];
        (p, vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    }

    #[test]
    fn stl_layout_and_ply_header() {
        let dir = std::env::temp_dir().join(format!("softreach-surf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (p, t) = tetra();
        let stl = dir.join("t.stl");
        write_stl(&stl, "solid test", &p, &t).unwrap();
        let b = std::fs::read(&stl).unwrap();
        assert_eq!(b.len(), 84 + 50 * 4);
        assert!(!b.starts_with(b"solid"));
        assert_eq!(u32::from_le_bytes(b[80..84].try_into().unwrap()), 4);
        // First normal: triangle (0, 2, 1) faces −z.
        let nz = f32::from_le_bytes(b[92..96].try_into().unwrap());
        assert_eq!(nz, -1.0);
        let ply = dir.join("t.ply");
        let d = [0.5, 1.0, 2.0, 3.0];
        let f = [0.0, 1.0, 0.0, 0.0];
        write_ply(&ply, "test", &p, &[("distance", &d)], &t, &[("folded", &f)]).unwrap();
        let s = std::fs::read_to_string(&ply).unwrap();
        assert!(s.starts_with("ply\nformat ascii 1.0\ncomment test\nelement vertex 4\n"));
        assert!(s.contains("property double distance\nelement face 4\n"));
        assert!(s.contains("\n3 0 1 3 1\n"));
        assert!(write_ply(&ply, "", &p, &[("a b", &d)], &t, &[]).is_err());
        assert!(write_stl(&stl, "", &p, &[[0, 1, 9]]).is_err());
        std::fs::remove_dir_all(dir).ok();
    }
}
