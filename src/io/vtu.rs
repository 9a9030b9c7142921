//! VTK XML writers for ParaView: tetrahedral meshes with fields (`.vtu`; linear meshes as
//! `VTK_TETRA` cells, quadratic ones as `VTK_QUADRATIC_TETRA` so that curved elements are drawn
//! curved) and point clouds (`.vtp`). ASCII, full `f64` precision (shortest round-trip exponent form, e.g. `1.25e-3`),
//! written atomically through [`super::atomic::write_atomic`].

use super::atomic::write_atomic;
use crate::error::{Error, Result};
use crate::mesh::TetMesh;
use nalgebra::Vector3;
use std::io::{self, Write};
use std::path::Path;

/// A field with one value per point.
#[derive(Debug, Clone, Copy)]
pub enum PointField<'a> {
    /// Named scalar field, shape (n_points,).
    Scalar(&'a str, &'a [f64]),
    /// Named 3-vector field (e.g. the displacement, m), shape (n_points,).
    Vector(&'a str, &'a [Vector3<f64>]),
}

/// A field with one value per cell.
#[derive(Debug, Clone, Copy)]
pub enum CellField<'a> {
    /// Named scalar field (e.g. element quality), shape (n_cells,).
    Scalar(&'a str, &'a [f64]),
}

/// VTK cell type of the linear tetrahedron.
const VTK_TETRA: u8 = 10;
/// VTK cell type of the 10-node tetrahedron (corners, then mid-edge nodes in
/// [`crate::mesh::EDGES`] order, which is VTK's).
const VTK_QUADRATIC_TETRA: u8 = 24;

impl PointField<'_> {
    fn name(&self) -> &str {
        match self {
            PointField::Scalar(n, _) | PointField::Vector(n, _) => n,
        }
    }
    fn len(&self) -> usize {
        match self {
            PointField::Scalar(_, v) => v.len(),
            PointField::Vector(_, v) => v.len(),
        }
    }
    /// Index of the first non-finite entry.
    fn first_non_finite(&self) -> Option<usize> {
        match self {
            PointField::Scalar(_, v) => v.iter().position(|x| !x.is_finite()),
            PointField::Vector(_, v) => first_non_finite_vector(v),
        }
    }
}

fn first_non_finite_vector(v: &[Vector3<f64>]) -> Option<usize> {
    v.iter().position(|x| x.iter().any(|c| !c.is_finite()))
}

/// Write the elements of `mesh` placed at `points` (m, one per mesh node: `mesh.nodes` for the
/// rest shape, or the deformed positions) as a VTK XML UnstructuredGrid (`.vtu`, ASCII, version
/// 0.1) with the given point data (one value per node, mid-edge nodes included) and cell data
/// (one value per element). A linear mesh gives `VTK_TETRA` cells (type 10, 4 points each), a
/// quadratic one `VTK_QUADRATIC_TETRA` cells (type 24, 10 points each in
/// [`crate::mesh::EDGES`] order).
///
/// Errors: [`Error::InvalidArgument`] if a field's length is not `points.len()` (point data) or the
/// number of elements (cell data), a field name is empty or repeated, a cell refers to a missing
/// point, the mesh has mid-edge nodes for some elements only, or a coordinate or value is NaN or
/// infinite (VTK's ASCII reader cannot read them); [`Error::Io`] if the file cannot be written.
pub fn write_vtu(
    path: &Path,
    points: &[Vector3<f64>],
    mesh: &TetMesh,
    point_fields: &[PointField<'_>],
    cell_fields: &[CellField<'_>],
) -> Result<()> {
    check_points(points)?;
    let tets = &mesh.tets;
    if !mesh.edge_nodes.is_empty() && mesh.edge_nodes.len() != tets.len() {
        return Err(Error::InvalidArgument(format!(
            "the mesh has {} elements but mid-edge nodes for {}",
            tets.len(),
            mesh.edge_nodes.len()
        )));
    }
    let (per_cell, cell_type) = if mesh.edge_nodes.is_empty() {
        (4, VTK_TETRA)
    } else {
        (10, VTK_QUADRATIC_TETRA)
    };
    if let Some((e, v)) = (0..tets.len()).find_map(|e| {
        mesh.element_nodes(e)
            .find(|&v| v >= points.len())
            .map(|v| (e, v))
    }) {
        return Err(Error::InvalidArgument(format!(
            "cell {e} refers to point {v}, but there are only {} points",
            points.len()
        )));
    }
    check_point_fields(point_fields, points.len())?;
    check_cell_fields(cell_fields, tets.len())?;
    write_atomic(path, |w| {
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            w,
            r#"<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">"#
        )?;
        writeln!(w, "  <UnstructuredGrid>")?;
        writeln!(
            w,
            r#"    <Piece NumberOfPoints="{}" NumberOfCells="{}">"#,
            points.len(),
            tets.len()
        )?;
        write_point_data(w, point_fields)?;
        write_cell_data(w, cell_fields)?;
        write_points(w, points)?;
        writeln!(w, "      <Cells>")?;
        write_int_array(
            w,
            "Int64",
            "connectivity",
            (0..tets.len()).flat_map(|e| mesh.element_nodes(e)),
            per_cell,
        )?;
        write_int_array(
            w,
            "Int64",
            "offsets",
            (1..=tets.len()).map(|c| per_cell * c),
            10,
        )?;
        write_int_array(
            w,
            "UInt8",
            "types",
            tets.iter().map(|_| usize::from(cell_type)),
            20,
        )?;
        writeln!(w, "      </Cells>")?;
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </UnstructuredGrid>")?;
        writeln!(w, "</VTKFile>")
    })
}

/// Write `points` (m) as a VTK XML PolyData point cloud (`.vtp`, ASCII, one vertex cell per
/// point) with the given point data, e.g. workspace boundary points with their ray index.
///
/// Errors: as [`write_vtu`] for the points and point fields.
pub fn write_vtp_points(
    path: &Path,
    points: &[Vector3<f64>],
    point_fields: &[PointField<'_>],
) -> Result<()> {
    write_vtp(path, points, &[], point_fields, &[])
}

/// Write `points` (m) and the triangles `polys` (indices into `points`) as VTK XML PolyData
/// (`.vtp`, ASCII): one vertex cell per point, then one polygon cell per triangle, so ParaView
/// shows both the points and the surface. Cell fields have one value per cell in that order:
/// shape (n_points + n_triangles,).
///
/// Errors: as [`write_vtu`] for the points, the cells and the fields.
pub fn write_vtp(
    path: &Path,
    points: &[Vector3<f64>],
    polys: &[[usize; 3]],
    point_fields: &[PointField<'_>],
    cell_fields: &[CellField<'_>],
) -> Result<()> {
    check_points(points)?;
    check_point_fields(point_fields, points.len())?;
    let n = points.len();
    if let Some((e, &v)) = polys
        .iter()
        .enumerate()
        .find_map(|(e, t)| t.iter().find(|&&v| v >= n).map(|v| (e, v)))
    {
        return Err(Error::InvalidArgument(format!(
            "polygon {e} refers to point {v}, but there are only {n} points"
        )));
    }
    check_cell_fields(cell_fields, n + polys.len())?;
    let np = polys.len();
    write_atomic(path, |w| {
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            w,
            r#"<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">"#
        )?;
        writeln!(w, "  <PolyData>")?;
        writeln!(
            w,
            r#"    <Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="{np}">"#
        )?;
        write_point_data(w, point_fields)?;
        write_cell_data(w, cell_fields)?;
        write_points(w, points)?;
        writeln!(w, "      <Verts>")?;
        write_int_array(w, "Int64", "connectivity", 0..n, 10)?;
        write_int_array(w, "Int64", "offsets", 1..=n, 10)?;
        writeln!(w, "      </Verts>")?;
        if np > 0 {
            writeln!(w, "      <Polys>")?;
            write_int_array(
                w,
                "Int64",
                "connectivity",
                polys.iter().flatten().copied(),
                9,
            )?;
            write_int_array(w, "Int64", "offsets", (1..=np).map(|c| 3 * c), 10)?;
            writeln!(w, "      </Polys>")?;
        }
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </PolyData>")?;
        writeln!(w, "</VTKFile>")
    })
}

fn check_points(points: &[Vector3<f64>]) -> Result<()> {
    match first_non_finite_vector(points) {
        Some(i) => Err(Error::InvalidArgument(format!(
            "point {i} has a non-finite coordinate {:?}; only finite positions can be written",
            points[i].as_slice()
        ))),
        None => Ok(()),
    }
}

fn check_names<'n>(kind: &str, names: impl Iterator<Item = &'n str>) -> Result<()> {
    let mut seen: Vec<&str> = Vec::new();
    for name in names {
        if name.is_empty() {
            return Err(Error::InvalidArgument(format!(
                "a {kind} field has an empty name"
            )));
        }
        if seen.contains(&name) {
            return Err(Error::InvalidArgument(format!(
                "{kind} field '{name}' is given twice; field names must be unique"
            )));
        }
        seen.push(name);
    }
    Ok(())
}

fn check_point_fields(fields: &[PointField<'_>], n_points: usize) -> Result<()> {
    check_names("point", fields.iter().map(PointField::name))?;
    for f in fields {
        if f.len() != n_points {
            return Err(Error::InvalidArgument(format!(
                "point field '{}' has {} values but there are {n_points} points",
                f.name(),
                f.len()
            )));
        }
        if let Some(i) = f.first_non_finite() {
            return Err(Error::InvalidArgument(format!(
                "point field '{}' has a non-finite value at point {i}",
                f.name()
            )));
        }
    }
    Ok(())
}

fn check_cell_fields(fields: &[CellField<'_>], n_cells: usize) -> Result<()> {
    check_names("cell", fields.iter().map(|CellField::Scalar(n, _)| *n))?;
    for CellField::Scalar(name, v) in fields {
        if v.len() != n_cells {
            return Err(Error::InvalidArgument(format!(
                "cell field '{name}' has {} values but there are {n_cells} cells",
                v.len()
            )));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "cell field '{name}' has a non-finite value at cell {i}"
            )));
        }
    }
    Ok(())
}

/// Escape a field name for use inside a double-quoted XML attribute.
fn xml_attr(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(c),
        }
    }
    out
}

fn write_point_data(w: &mut dyn Write, fields: &[PointField<'_>]) -> io::Result<()> {
    if fields.is_empty() {
        return Ok(());
    }
    // Mark the first scalar and vector field as active so ParaView colours by them by default.
    let mut active = String::new();
    if let Some(f) = fields.iter().find(|f| matches!(f, PointField::Scalar(..))) {
        active.push_str(&format!(r#" Scalars="{}""#, xml_attr(f.name())));
    }
    if let Some(f) = fields.iter().find(|f| matches!(f, PointField::Vector(..))) {
        active.push_str(&format!(r#" Vectors="{}""#, xml_attr(f.name())));
    }
    writeln!(w, "      <PointData{active}>")?;
    for f in fields {
        match f {
            PointField::Scalar(name, v) => write_scalar_array(w, name, v)?,
            PointField::Vector(name, v) => write_vector_array(w, Some(name), v)?,
        }
    }
    writeln!(w, "      </PointData>")
}

fn write_cell_data(w: &mut dyn Write, fields: &[CellField<'_>]) -> io::Result<()> {
    let Some(CellField::Scalar(first, _)) = fields.first() else {
        return Ok(());
    };
    writeln!(w, r#"      <CellData Scalars="{}">"#, xml_attr(first))?;
    for CellField::Scalar(name, v) in fields {
        write_scalar_array(w, name, v)?;
    }
    writeln!(w, "      </CellData>")
}

fn write_points(w: &mut dyn Write, points: &[Vector3<f64>]) -> io::Result<()> {
    writeln!(w, "      <Points>")?;
    write_vector_array(w, None, points)?;
    writeln!(w, "      </Points>")
}

fn write_scalar_array(w: &mut dyn Write, name: &str, v: &[f64]) -> io::Result<()> {
    writeln!(
        w,
        r#"        <DataArray type="Float64" Name="{}" format="ascii">"#,
        xml_attr(name)
    )?;
    for row in v.chunks(6) {
        write!(w, "         ")?;
        for x in row {
            write!(w, " {x:e}")?;
        }
        writeln!(w)?;
    }
    writeln!(w, "        </DataArray>")
}

fn write_vector_array(w: &mut dyn Write, name: Option<&str>, v: &[Vector3<f64>]) -> io::Result<()> {
    let name = name.map_or(String::new(), |n| format!(r#" Name="{}""#, xml_attr(n)));
    writeln!(
        w,
        r#"        <DataArray type="Float64"{name} NumberOfComponents="3" format="ascii">"#
    )?;
    for x in v {
        writeln!(w, "          {:e} {:e} {:e}", x.x, x.y, x.z)?;
    }
    writeln!(w, "        </DataArray>")
}

fn write_int_array(
    w: &mut dyn Write,
    ty: &str,
    name: &str,
    values: impl Iterator<Item = usize>,
    per_line: usize,
) -> io::Result<()> {
    writeln!(
        w,
        r#"        <DataArray type="{ty}" Name="{name}" format="ascii">"#
    )?;
    let mut in_line = 0;
    for v in values {
        if in_line == 0 {
            write!(w, "         ")?;
        }
        write!(w, " {v}")?;
        in_line += 1;
        if in_line == per_line {
            writeln!(w)?;
            in_line = 0;
        }
    }
    if in_line > 0 {
        writeln!(w)?;
    }
    writeln!(w, "        </DataArray>")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;
    use std::path::PathBuf;

    fn test_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("softreach-vtu-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    /// The whitespace-separated content of the `DataArray` whose opening tag contains `key`
    /// (e.g. `Name="offsets"`).
    fn array<'a>(xml: &'a str, key: &str) -> Vec<&'a str> {
        let start = xml.find(key).unwrap_or_else(|| panic!("{key} not found"));
        let open = start + xml[start..].find('>').unwrap() + 1;
        let close = open + xml[open..].find("</DataArray>").unwrap();
        xml[open..close].split_whitespace().collect()
    }

    fn floats(xml: &str, key: &str) -> Vec<f64> {
        array(xml, key).iter().map(|s| s.parse().unwrap()).collect()
    }

    fn mesh_of(tets: Vec<[usize; 4]>) -> TetMesh {
        TetMesh {
            nodes: vec![],
            tets,
            edge_nodes: vec![],
        }
    }

    fn two_tets() -> (Vec<Vector3<f64>>, TetMesh) {
        let pts = vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.1, 0.0, 0.0),
            Vector3::new(0.0, 1.0 / 3.0, 0.0),
            Vector3::new(0.0, 0.0, -2.5e17),
            Vector3::new(1e-300, f64::MIN_POSITIVE, -0.0),
        ];
        let mut mesh = mesh_of(vec![[0, 1, 2, 3], [1, 2, 3, 4]]);
        mesh.nodes = pts.clone();
        (pts, mesh)
    }

    #[test]
    fn vtu_structure_and_round_trip() {
        let dir = test_dir("vtu");
        let path = dir.join("mesh.vtu");
        let (pts, mesh) = two_tets();
        let temp: Vec<f64> = (0..5).map(|i| 0.1 * i as f64 + 1.0 / 7.0).collect();
        let disp: Vec<Vector3<f64>> = pts.iter().map(|p| p * 0.5 + Vector3::x() * 1e-9).collect();
        let quality = [0.25, std::f64::consts::PI];
        write_vtu(
            &path,
            &pts,
            &mesh,
            &[
                PointField::Scalar("temp", &temp),
                PointField::Vector("u <m>", &disp),
            ],
            &[CellField::Scalar("quality", &quality)],
        )
        .unwrap();
        let xml = fs::read_to_string(&path).unwrap();
        assert!(xml.starts_with("<?xml"));
        assert!(xml.contains(r#"type="UnstructuredGrid" version="0.1""#));
        assert!(xml.contains(r#"NumberOfPoints="5" NumberOfCells="2""#));
        assert!(
            xml.contains(r#"Scalars="temp" Vectors="u &lt;m&gt;""#),
            "{xml}"
        );
        assert_eq!(
            array(&xml, r#"Name="connectivity""#),
            "0 1 2 3 1 2 3 4".split(' ').collect::<Vec<_>>()
        );
        assert_eq!(array(&xml, r#"Name="offsets""#), vec!["4", "8"]);
        assert_eq!(array(&xml, r#"Name="types""#), vec!["10", "10"]);

        let xs = floats(&xml[xml.find("<Points>").unwrap()..], "<DataArray");
        let expected: Vec<f64> = pts.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        assert_eq!(xs.len(), 15);
        for (a, b) in xs.iter().zip(&expected) {
            assert_eq!(a.to_bits(), b.to_bits(), "{a} vs {b}");
        }
        assert_eq!(floats(&xml, r#"Name="temp""#), temp);
        let u = floats(&xml, r#"Name="u &lt;m&gt;""#);
        assert_eq!(
            u,
            disp.iter()
                .flat_map(|p| [p.x, p.y, p.z])
                .collect::<Vec<_>>()
        );
        assert_eq!(floats(&xml, r#"Name="quality""#), quality);
        assert!(xml.trim_end().ends_with("</VTKFile>"));
        // Tags balance.
        for tag in [
            "VTKFile",
            "UnstructuredGrid",
            "Piece",
            "PointData",
            "CellData",
            "Points",
            "Cells",
            "DataArray",
        ] {
            assert_eq!(
                xml.matches(&format!("<{tag}")).count(),
                xml.matches(&format!("</{tag}>")).count(),
                "{tag}"
            );
        }
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn vtp_point_cloud() {
        let dir = test_dir("vtp");
        let path = dir.join("cloud.vtp");
        let pts: Vec<Vector3<f64>> = (0..12).map(|i| Vector3::new(i as f64, 0.5, -1.0)).collect();
        let ray: Vec<f64> = (0..12).map(|i| i as f64).collect();
        write_vtp_points(&path, &pts, &[PointField::Scalar("ray", &ray)]).unwrap();
        let xml = fs::read_to_string(&path).unwrap();
        assert!(xml.contains(r#"type="PolyData""#));
        assert!(xml.contains(r#"NumberOfPoints="12" NumberOfVerts="12""#));
        let conn: Vec<usize> = array(&xml, r#"Name="connectivity""#)
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        assert_eq!(conn, (0..12).collect::<Vec<_>>());
        let offs: Vec<usize> = array(&xml, r#"Name="offsets""#)
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        assert_eq!(offs, (1..=12).collect::<Vec<_>>());
        assert_eq!(floats(&xml, r#"Name="ray""#), ray);
        assert_eq!(
            floats(&xml[xml.find("<Points>").unwrap()..], "<DataArray").len(),
            36
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn vtp_points_and_polygons() {
        let dir = test_dir("vtp-polys");
        let path = dir.join("surface.vtp");
        let pts = vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()];
        let tris = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let folded = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
        write_vtp(
            &path,
            &pts,
            &tris,
            &[],
            &[CellField::Scalar("folded", &folded)],
        )
        .unwrap();
        let xml = fs::read_to_string(&path).unwrap();
        assert!(xml.contains(
            r#"NumberOfVerts="4" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="4""#
        ));
        let polys = &xml[xml.find("<Polys>").unwrap()..];
        let conn: Vec<usize> = array(polys, r#"Name="connectivity""#)
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        assert_eq!(conn, tris.iter().flatten().copied().collect::<Vec<_>>());
        let offs: Vec<usize> = array(polys, r#"Name="offsets""#)
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        assert_eq!(offs, vec![3, 6, 9, 12]);
        assert_eq!(floats(&xml, r#"Name="folded""#), folded);
        // One cell value per vertex cell and per polygon.
        let e = write_vtp(
            &path,
            &pts,
            &tris,
            &[],
            &[CellField::Scalar("f", &[0.0; 4])],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("4 values but there are 8 cells"), "{e}");
        assert!(write_vtp(&path, &pts, &[[0, 1, 7]], &[], &[]).is_err());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_inputs_are_invalid_arguments_and_write_nothing() {
        let dir = test_dir("bad");
        let path = dir.join("bad.vtu");
        let (pts, mesh) = two_tets();
        let short = [1.0; 4];
        let nan = [0.0, f64::NAN, 0.0, 0.0, 0.0];
        let invalid = |r: Result<()>| match r {
            Err(Error::InvalidArgument(m)) => m,
            other => panic!("expected an invalid-argument error, got {other:?}"),
        };
        let m = invalid(write_vtu(
            &path,
            &pts,
            &mesh,
            &[PointField::Scalar("s", &short)],
            &[],
        ));
        assert!(
            m.contains("'s'") && m.contains("4 values") && m.contains("5 points"),
            "{m}"
        );
        let m = invalid(write_vtu(
            &path,
            &pts,
            &mesh,
            &[],
            &[CellField::Scalar("q", &short)],
        ));
        assert!(m.contains("'q'") && m.contains("2 cells"), "{m}");
        let m = invalid(write_vtu(
            &path,
            &pts,
            &mesh_of(vec![[0, 1, 2, 5]]),
            &[],
            &[],
        ));
        assert!(m.contains("cell 0") && m.contains("point 5"), "{m}");
        let m = invalid(write_vtu(
            &path,
            &pts,
            &mesh,
            &[PointField::Scalar("s", &nan)],
            &[],
        ));
        assert!(m.contains("non-finite") && m.contains("point 1"), "{m}");
        let m = invalid(write_vtu(
            &path,
            &pts,
            &mesh,
            &[
                PointField::Scalar("s", &nan[..]),
                PointField::Vector("s", &pts),
            ],
            &[],
        ));
        assert!(m.contains("twice"), "{m}");
        let mut bad_pts = pts.clone();
        bad_pts[3].y = f64::INFINITY;
        let m = invalid(write_vtp_points(&path, &bad_pts, &[]));
        assert!(m.contains("point 3"), "{m}");
        let mut partial = mesh.elevate(|_, _, p| p);
        partial.edge_nodes.pop();
        let m = invalid(write_vtu(&path, &partial.nodes, &partial, &[], &[]));
        assert!(m.contains("mid-edge nodes for 1"), "{m}");
        let q = mesh.elevate(|_, _, p| p);
        let m = invalid(write_vtu(&path, &pts, &q, &[], &[]));
        assert!(m.contains("cell 0") && m.contains("point 5"), "{m}");
        assert!(fs::read_dir(&dir).unwrap().next().is_none());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn quadratic_mesh_is_written_as_quadratic_tetrahedra() {
        let dir = test_dir("p2");
        let path = dir.join("p2.vtu");
        let mesh = TetMesh {
            nodes: vec![
                Vector3::new(0.0, 0.0, 0.0),
                Vector3::new(1.0, 0.0, 0.0),
                Vector3::new(0.0, 1.0, 0.0),
                Vector3::new(0.0, 0.0, 1.0),
            ],
            tets: vec![[0, 1, 2, 3]],
            edge_nodes: vec![],
        };
        // Bow the mid-edge nodes out of the edges from node 0 so the cell is curved.
        let bow =
            |a: &Vector3<f64>, mid: Vector3<f64>| if *a == mesh.nodes[0] { mid * 1.1 } else { mid };
        let q = mesh.elevate(|a, _, mid| bow(a, mid));
        let n = q.n_nodes();
        assert_eq!(n, 10);
        let ids: Vec<f64> = (0..n).map(|i| i as f64).collect();
        write_vtu(
            &path,
            &q.nodes,
            &q,
            &[PointField::Scalar("id", &ids)],
            &[CellField::Scalar("e", &[7.0])],
        )
        .unwrap();
        let xml = fs::read_to_string(&path).unwrap();
        assert!(
            xml.contains(r#"NumberOfPoints="10" NumberOfCells="1""#),
            "{xml}"
        );
        assert_eq!(array(&xml, r#"Name="types""#), vec!["24"]);
        assert_eq!(array(&xml, r#"Name="offsets""#), vec!["10"]);
        let conn: Vec<usize> = array(&xml, r#"Name="connectivity""#)
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        assert_eq!(conn, q.element_nodes(0).collect::<Vec<_>>());
        // VTK's order: connectivity entry 4 + k is the node on edge EDGES[k].
        let x = floats(&xml[xml.find("<Points>").unwrap()..], "<DataArray");
        assert_eq!(x.len(), 30);
        let point = |v: usize| Vector3::new(x[3 * v], x[3 * v + 1], x[3 * v + 2]);
        for (k, [i, j]) in crate::mesh::EDGES.iter().enumerate() {
            let (a, b) = (conn[*i].min(conn[*j]), conn[*i].max(conn[*j]));
            let expected = bow(&point(a), (point(a) + point(b)) * 0.5);
            assert_eq!(point(conn[4 + k]), expected, "edge {k}");
        }
        assert_eq!(floats(&xml, r#"Name="id""#), ids);
        assert_eq!(floats(&xml, r#"Name="e""#), vec![7.0]);
        // A linear mesh keeps 4-node cells.
        write_vtu(&path, &mesh.nodes, &mesh, &[], &[]).unwrap();
        let xml = fs::read_to_string(&path).unwrap();
        assert_eq!(array(&xml, r#"Name="types""#), vec!["10"]);
        assert_eq!(array(&xml, r#"Name="connectivity""#).len(), 4);
        fs::remove_dir_all(&dir).unwrap();
    }
}
