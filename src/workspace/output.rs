//! The output stage of a boundary run: the point table and summary, the surface built from the
//! finished points ([`Surface`]), and the files for other tools (ParaView, MeshLab, Blender, a
//! browser) and people (plots).

use super::boundary::{BoundaryPoint, PointKind, PointLabel, write_csv};
use super::run::BoundaryRun;
use super::surface::{Surface, SurfaceStats};
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use crate::io::plot::{Layer, SurfaceView, views};
use crate::io::surface::{write_ply, write_stl};
use crate::io::viewer::{Column, ViewerData, write_viewer};
use crate::io::vtu::{CellField, PointField, write_vtp};
use nalgebra::Vector3;
use std::collections::HashMap;
use std::path::Path;

/// Files [`write_surface_outputs`] writes (beside `boundary.csv` and `summary.json`).
pub const SURFACE_FILES: &[&str] = &[
    "boundary.vtp",
    "boundary.stl",
    "boundary.ply",
    "boundary.html",
    "boundary.png",
    "boundary.svg",
];

/// Write `boundary.csv`, `summary.json` (the run's summary with a `surface` object: the
/// [`SurfaceStats`], or null when the points do not form a full sweep, e.g. an interrupted
/// run) and the files of [`write_surface_outputs`] into `dir` (created if needed), each
/// atomically. Returns the surface's numbers.
pub fn write_boundary_outputs(
    dir: &Path,
    run: &BoundaryRun,
    n_u: usize,
) -> Result<Option<SurfaceStats>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write_csv(&dir.join("boundary.csv"), &run.points, n_u)?;
    let surface = match Surface::build(&run.points) {
        Ok(s) => Some(s),
        Err(e) => {
            log::info!("no surface: {e}");
            None
        }
    };
    let unserializable = |e: serde_json::Error| {
        Error::internal(
            format!("summary.json: {e}"),
            "the run summary to serialize as JSON",
        )
    };
    let mut json = serde_json::to_value(&run.summary).map_err(unserializable)?;
    json["surface"] =
        serde_json::to_value(surface.as_ref().map(|s| &s.stats)).map_err(unserializable)?;
    let text = serde_json::to_string_pretty(&json).map_err(unserializable)?;
    write_atomic(&dir.join("summary.json"), |w| w.write_all(text.as_bytes()))?;
    write_surface_outputs(dir, &run.points, n_u, surface.as_ref())?;
    Ok(surface.map(|s| s.stats))
}

/// Write the boundary's points and, when given, its surface into `dir`: `boundary.vtp` (points
/// with `distance`, `label`, `gap`, `iterations`, `u1..`, the surface as polygons with the cell
/// fields `folded`, `patch` and `vertex` (1 on the point cells)), `boundary.stl`,
/// `boundary.ply` (surface only), `boundary.html` (3D viewer), `boundary.png`/`.svg` (three
/// views and the 3D view). Plot and viewer failures (e.g. no font) are warnings.
pub fn write_surface_outputs(
    dir: &Path,
    points: &[BoundaryPoint],
    n_u: usize,
    surface: Option<&Surface>,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    // VTK's ASCII reader cannot hold non-finite values: a failed point without a finite iterate
    // stays in the CSV (with its status) but is left out of the other files.
    let kept: Vec<&BoundaryPoint> = points
        .iter()
        .filter(|p| {
            p.p.iter().all(|c| c.is_finite())
                && p.distance.is_finite()
                && p.u.iter().all(|u| u.is_finite())
        })
        .collect();
    let at: HashMap<usize, usize> = kept.iter().enumerate().map(|(k, p)| (p.index, k)).collect();
    let pts: Vec<Vector3<f64>> = kept.iter().map(|p| p.p).collect();
    // The surface in the kept points' numbering (a vertex is always a finite boundary point).
    let (tris, folded, patch): (Vec<[usize; 3]>, Vec<bool>, Vec<bool>) = match surface {
        Some(s) => {
            let mut out = (Vec::new(), Vec::new(), Vec::new());
            for (k, t) in s.triangles.iter().enumerate() {
                let m: Option<Vec<usize>> =
                    t.iter().map(|&v| at.get(&s.rows[v]).copied()).collect();
                if let Some(m) = m {
                    out.0.push([m[0], m[1], m[2]]);
                    out.1.push(s.folded[k]);
                    out.2.push(s.patch[k]);
                }
            }
            out
        }
        None => Default::default(),
    };
    let column =
        |f: &dyn Fn(&BoundaryPoint) -> f64| -> Vec<f64> { kept.iter().map(|p| f(p)).collect() };
    let dist = column(&|p| p.distance);
    let label = column(&|p| match p.label {
        PointLabel::Boundary => 0.0,
        PointLabel::Interior => 1.0,
        PointLabel::Failed => 2.0,
        PointLabel::Excluded => 3.0,
    });
    let kind = column(&|p| f64::from(u8::from(p.kind == PointKind::Gap)));
    let iters = column(&|p| p.iterations as f64);
    let contact = column(&|p| f64::from(u8::from(p.self_contact)));
    let us: Vec<Vec<f64>> = (0..n_u).map(|k| column(&|p| p.u[k])).collect();
    let names: Vec<String> = (1..=n_u).map(|k| format!("u{k}")).collect();
    let mut fields = vec![
        PointField::Scalar("distance", &dist),
        PointField::Scalar("label", &label),
        PointField::Scalar("gap", &kind),
        PointField::Scalar("iterations", &iters),
        PointField::Scalar("self_contact", &contact),
    ];
    for k in 0..n_u {
        fields.push(PointField::Scalar(&names[k], &us[k]));
    }
    let flag = |v: &[bool]| -> Vec<f64> {
        std::iter::repeat_n(0.0, pts.len())
            .chain(v.iter().map(|&b| f64::from(u8::from(b))))
            .collect()
    };
    let (cell_folded, cell_patch) = (flag(&folded), flag(&patch));
    let cell_vertex: Vec<f64> = std::iter::repeat_n(1.0, pts.len())
        .chain(std::iter::repeat_n(0.0, tris.len()))
        .collect();
    let cells = [
        CellField::Scalar("folded", &cell_folded),
        CellField::Scalar("patch", &cell_patch),
        CellField::Scalar("vertex", &cell_vertex),
    ];
    write_vtp(&dir.join("boundary.vtp"), &pts, &tris, &fields, &cells)?;
    if let Some(s) = surface {
        let title = format!(
            "workspace boundary, {} triangles, volume {:.4} cm3",
            s.triangles.len(),
            s.stats.volume_cm3
        );
        write_stl(&dir.join("boundary.stl"), &title, &s.vertices, &s.triangles)?;
        let vrow: Vec<f64> = s.rows.iter().map(|&r| r as f64).collect();
        let vdist: Vec<f64> = s.rows.iter().map(|&r| points[r].distance).collect();
        let vgap: Vec<f64> = s
            .rows
            .iter()
            .map(|&r| f64::from(u8::from(points[r].kind == PointKind::Gap)))
            .collect();
        let f = |v: &[bool]| -> Vec<f64> { v.iter().map(|&b| f64::from(u8::from(b))).collect() };
        let (ffold, fpatch) = (f(&s.folded), f(&s.patch));
        write_ply(
            &dir.join("boundary.ply"),
            &format!(
                "softreach workspace boundary (m); volume {:e} m3, area {:e} m2\nrow: row of boundary.csv",
                s.stats.volume, s.stats.area
            ),
            &s.vertices,
            &[("row", &vrow), ("distance", &vdist), ("gap", &vgap)],
            &s.triangles,
            &[("folded", &ffold), ("patch", &fpatch)],
        )?;
    }
    let mut info = Vec::new();
    if let Some(s) = surface {
        info.extend(summary_lines(&s.stats));
    }
    let mut columns = vec![
        Column {
            name: "distance (m)".into(),
            values: dist.clone(),
            categories: None,
        },
        Column {
            name: "label".into(),
            values: label.clone(),
            categories: Some(vec![
                "boundary".into(),
                "interior".into(),
                "failed".into(),
                "excluded".into(),
            ]),
        },
        Column {
            name: "kind".into(),
            values: kind.clone(),
            categories: Some(vec!["ray".into(), "gap".into()]),
        },
        Column {
            name: "self-contact".into(),
            values: contact.clone(),
            categories: Some(vec!["free".into(), "self-contact".into()]),
        },
        Column {
            name: "iterations".into(),
            values: iters.clone(),
            categories: None,
        },
        Column {
            name: "z (m)".into(),
            values: pts.iter().map(|p| p.z).collect(),
            categories: None,
        },
    ];
    for (k, u) in us.iter().enumerate() {
        columns.insert(
            1 + k,
            Column {
                name: format!("u{} (N)", k + 1),
                values: u.clone(),
                categories: None,
            },
        );
    }
    let n_boundary = kept
        .iter()
        .filter(|p| p.label == PointLabel::Boundary)
        .count();
    let title = format!("Workspace boundary ({n_boundary} points)");
    if !pts.is_empty() {
        let data = ViewerData {
            title: title.clone(),
            info,
            points: pts.clone(),
            columns,
            triangles: tris.clone(),
            folded: folded.clone(),
        };
        if let Err(e) = write_viewer(&dir.join("boundary.html"), &data) {
            log::warn!("viewer not written: {e}");
        }
    }
    let by = |l: PointLabel| -> Vec<Vector3<f64>> {
        kept.iter().filter(|p| p.label == l).map(|p| p.p).collect()
    };
    let (b, i, f, x) = (
        by(PointLabel::Boundary),
        by(PointLabel::Interior),
        by(PointLabel::Failed),
        by(PointLabel::Excluded),
    );
    // The boundary points always; the other labels when there are any.
    let layers: Vec<Layer<'_>> = [
        ("boundary", &b, (30, 160, 60), 2),
        ("interior (gap)", &i, (240, 150, 20), 2),
        ("failed", &f, (220, 30, 30), 3),
        ("excluded (self-contact)", &x, (150, 150, 150), 2),
    ]
    .into_iter()
    .enumerate()
    .filter(|(k, (_, points, _, _))| *k == 0 || !points.is_empty())
    .map(|(_, (name, points, color, size))| Layer {
        name,
        points,
        color,
        size,
    })
    .collect();
    let view = surface.map(|s| SurfaceView {
        vertices: &s.vertices,
        triangles: &s.triangles,
        folded: &s.folded,
    });
    let title = match surface {
        Some(s) => format!(
            "{title}: volume {:.2} cm³, area {:.2} cm², convex hull {:.2} cm³",
            s.stats.volume_cm3,
            s.stats.area_cm2,
            s.stats.hull_volume_cm3.unwrap_or(f64::NAN)
        ),
        None => title,
    };
    if let Err(e) = views(
        &title,
        &layers,
        view,
        Some(&dir.join("boundary.png")),
        Some(&dir.join("boundary.svg")),
    ) {
        log::warn!("plots not written: {e}");
    }
    Ok(())
}

/// The surface's numbers as text lines (CLI, viewer).
pub fn summary_lines(s: &SurfaceStats) -> Vec<String> {
    let mut out = vec![
        format!(
            "volume        {:.6e} m³ ({:.3} cm³)",
            s.volume, s.volume_cm3
        ),
        format!("area          {:.6e} m² ({:.3} cm²)", s.area, s.area_cm2),
        format!(
            "curved        {:.6e} m³ ({:.3} cm³), area {:.3} cm²: the surface bent to the outward normals v - p",
            s.curved_volume,
            s.curved_volume_cm3,
            s.curved_area * 1e4
        ),
    ];
    if let (Some(h), Some(hc)) = (s.hull_volume, s.hull_volume_cm3) {
        out.push(format!(
            "convex hull   {h:.6e} m³ ({hc:.3} cm³); volume / hull {:.4}",
            s.convexity.unwrap_or(f64::NAN)
        ));
    }
    out.push(format!(
        "surface       {} vertices ({} gap points inserted, {} left out; {} interior points left out), {} triangles, {}",
        s.vertices,
        s.gap_points_inserted,
        s.gap_points_left_out,
        s.interior_points,
        s.triangles,
        if s.closed { "closed" } else { "NOT closed" }
    ));
    out.push(format!(
        "folds         {} folded triangles ({:.2} % of the area){}",
        s.folded_triangles,
        100.0 * s.folded_area_fraction,
        if s.folded_triangles > 0 {
            ": the surface turns back on itself where the workspace is non-convex"
        } else {
            ""
        }
    ));
    if !s.failed_rays.is_empty() || s.holes > 0 {
        out.push(format!(
            "holes         {} (failed rays left out: {:?}), closed by {} patch triangles",
            s.holes, s.failed_rays, s.patch_triangles
        ));
    }
    out
}
