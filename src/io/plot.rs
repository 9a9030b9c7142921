//! Three-view scatter plots (Oxy, Ozy, Ozx) with one length scale for all panels, like the
//! paper's Figs. 8–10, as PNG and SVG; for a boundary with its surface, a fourth panel with an
//! oblique, shaded 3D view of the surface.
//!
//! Labels need a TrueType font: DejaVu Sans from Debian's `fonts-dejavu-core`
//! (`scripts/install-deps.sh` installs it), loaded once at run time.

use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use nalgebra::Vector3;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// One set of points drawn in one colour.
#[derive(Debug, Clone)]
pub struct Layer<'a> {
    /// Legend text.
    pub name: &'a str,
    /// Points (m).
    pub points: &'a [Vector3<f64>],
    /// RGB colour.
    pub color: (u8, u8, u8),
    /// Marker radius (px).
    pub size: u32,
}

/// Where the font is looked for.
pub const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// The font, loaded once; a missing or unusable font is an I/O error on its file.
fn font_ready() -> Result<()> {
    type Failure = (&'static str, std::io::ErrorKind, String);
    static FONT: OnceLock<std::result::Result<(), Failure>> = OnceLock::new();
    FONT.get_or_init(|| {
        for p in FONT_PATHS {
            if let Ok(bytes) = std::fs::read(p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                    .map_err(|_| {
                        (
                            *p,
                            std::io::ErrorKind::InvalidData,
                            "not a usable TrueType font".to_string(),
                        )
                    });
            }
        }
        Err((
            "DejaVuSans.ttf",
            std::io::ErrorKind::NotFound,
            format!(
                "no font for plot labels: install Debian's fonts-dejavu-core (looked in {})",
                FONT_PATHS.join(", ")
            ),
        ))
    })
    .clone()
    .map_err(|(path, kind, message)| Error::io(path, std::io::Error::new(kind, message)))
}

/// The plotting backend failed to draw (into memory or a string): nothing the caller gave
/// can cause that.
fn draw_failed(e: impl std::fmt::Display) -> Error {
    Error::internal(
        format!("plot: {e}"),
        "the plotting backend to draw the figure",
    )
}

/// A triangulated surface for the 3D panel.
#[derive(Debug, Clone, Copy)]
pub struct SurfaceView<'a> {
    /// Vertices (m).
    pub vertices: &'a [Vector3<f64>],
    /// Triangles, outward.
    pub triangles: &'a [[usize; 3]],
    /// Per triangle: folded (drawn red).
    pub folded: &'a [bool],
}

/// Draw the three views of `layers` into `png` and `svg` (either may be None).
pub fn three_view(
    title: &str,
    layers: &[Layer<'_>],
    png: Option<&Path>,
    svg: Option<&Path>,
) -> Result<()> {
    views(title, layers, None, png, svg)
}

/// The three views of `layers` and, when `surface` is given, a fourth panel with an oblique
/// view of it (seen from azimuth −60°, elevation 25°, z up; flat-shaded by one light from the
/// viewer's upper left; folded triangles red) into `png` and `svg` (either may be None).
pub fn views(
    title: &str,
    layers: &[Layer<'_>],
    surface: Option<SurfaceView<'_>>,
    png: Option<&Path>,
    svg: Option<&Path>,
) -> Result<()> {
    font_ready()?;
    let all: Vec<&Vector3<f64>> = layers.iter().flat_map(|l| l.points.iter()).collect();
    if all.is_empty() {
        return Err(Error::InvalidArgument("nothing to plot".into()));
    }
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in &all {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    // One scale for all panels: every panel spans the largest extent (plus a margin).
    let half = ((hi - lo).max() * 0.55).max(1e-6);
    let mid = (hi + lo) * 0.5;
    let size = if surface.is_some() {
        (2000u32, 560u32)
    } else {
        (1500u32, 560u32)
    };
    if let Some(path) = png {
        let tmp = path.with_extension("tmp.png");
        {
            let root = BitMapBackend::new(&tmp, size).into_drawing_area();
            draw(&root, title, layers, surface, mid, half).map_err(draw_failed)?;
            root.present()
                .map_err(|e| Error::io(&tmp, std::io::Error::other(format!("plot: {e}"))))?;
        }
        std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            Error::io(path, e)
        })?;
    }
    if let Some(path) = svg {
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
            draw(&root, title, layers, surface, mid, half).map_err(draw_failed)?;
            root.present().map_err(draw_failed)?;
        }
        write_atomic(path, |w| w.write_all(text.as_bytes()))?;
    }
    Ok(())
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    layers: &[Layer<'_>],
    surface: Option<SurfaceView<'_>>,
    mid: Vector3<f64>,
    half: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let panels = root.split_evenly((1, if surface.is_some() { 4 } else { 3 }));
    if let (Some(s), Some(panel)) = (surface, panels.get(3)) {
        draw_oblique(panel, s, mid)?;
    }
    // (horizontal axis, vertical axis, panel name)
    let views = [(0usize, 1usize, "Oxy"), (1, 2, "Ozy"), (0, 2, "Ozx")];
    let axis = ["x (mm)", "y (mm)", "z (mm)"];
    for (panel, (h, v, name)) in panels.iter().zip(views) {
        let mm = 1e3;
        let (h0, h1) = ((mid[h] - half) * mm, (mid[h] + half) * mm);
        let (v0, v1) = ((mid[v] - half) * mm, (mid[v] + half) * mm);
        let mut chart = ChartBuilder::on(panel)
            .caption(name, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(h0..h1, v0..v1)?;
        chart
            .configure_mesh()
            .x_desc(axis[h])
            .y_desc(axis[v])
            .x_labels(6)
            .y_labels(6)
            .draw()?;
        for l in layers {
            let c = RGBColor(l.color.0, l.color.1, l.color.2);
            chart
                .draw_series(
                    l.points
                        .iter()
                        .map(|p| Circle::new((p[h] * mm, p[v] * mm), l.size, c.filled())),
                )?
                .label(l.name)
                .legend(move |(x, y)| Circle::new((x, y), 4, c.filled()));
        }
        if name == "Oxy" {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()?;
        }
    }
    Ok(())
}

/// The 3D panel: painter's algorithm over the triangles, far ones first.
fn draw_oblique<DB: DrawingBackend>(
    panel: &DrawingArea<DB, plotters::coord::Shift>,
    s: SurfaceView<'_>,
    mid: Vector3<f64>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (az, el) = ((-60f64).to_radians(), 25f64.to_radians());
    // Towards the viewer, screen right and screen up.
    let eye = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    let right = Vector3::new(-az.sin(), az.cos(), 0.0);
    let up = eye.cross(&right);
    let light = (eye + up * 0.6 - right * 0.4).normalize();
    let mm = 1e3;
    // The panel spans what the surface covers on screen (square, centred).
    let r = s
        .vertices
        .iter()
        .map(|v| {
            let q = v - mid;
            q.dot(&right).abs().max(q.dot(&up).abs())
        })
        .fold(1e-6, f64::max)
        * 1.1
        * mm;
    let mut chart = ChartBuilder::on(panel)
        .caption("3D (azimuth -60°, elevation 25°)", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(-r..r, -r..r)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("screen right (mm)")
        .y_desc("screen up (mm)")
        .x_labels(6)
        .y_labels(6)
        .draw()?;
    let mut order: Vec<(f64, usize)> = s
        .triangles
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let c = (s.vertices[t[0]] + s.vertices[t[1]] + s.vertices[t[2]]) / 3.0;
            ((c - mid).dot(&eye), k)
        })
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    chart.draw_series(order.iter().map(|&(_, k)| {
        let t = s.triangles[k];
        let p: Vec<Vector3<f64>> = t.iter().map(|&v| s.vertices[v] - mid).collect();
        let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
        let lit = if n.norm() > 0.0 {
            0.35 + 0.65 * n.normalize().dot(&light).abs()
        } else {
            0.35
        };
        let base = if s.folded.get(k).copied().unwrap_or(false) {
            (220.0, 40.0, 40.0)
        } else {
            (110.0, 190.0, 130.0)
        };
        let shade = |x: f64| (x * lit).clamp(0.0, 255.0) as u8;
        let colour = RGBColor(shade(base.0), shade(base.1), shade(base.2));
        Polygon::new(
            p.iter()
                .map(|q| (q.dot(&right) * mm, q.dot(&up) * mm))
                .collect::<Vec<_>>(),
            colour.filled(),
        )
    }))?;
    Ok(())
}

/// The paper's validation figure (Figs. 8–10): the forward cloud in blue under the
/// optimization boundary in green, three views at one length scale.
pub fn overlay_three_view(
    title: &str,
    cloud: &[Vector3<f64>],
    boundary: &[Vector3<f64>],
    png: Option<&Path>,
    svg: Option<&Path>,
) -> Result<()> {
    let layers = [
        Layer {
            name: "forward cloud",
            points: cloud,
            color: (40, 90, 220),
            size: 1,
        },
        Layer {
            name: "optimization boundary",
            points: boundary,
            color: (30, 160, 60),
            size: 2,
        },
    ];
    three_view(title, &layers, png, svg)
}

/// One curve of a cost plot: `(n_u, value, extrapolated)` per point.
#[derive(Debug, Clone)]
pub struct CostSeries<'a> {
    /// Legend text.
    pub name: &'a str,
    /// RGB colour.
    pub color: (u8, u8, u8),
    /// Operations per point: (number of tendons, operations, extrapolated).
    pub operations: Vec<(f64, f64, bool)>,
    /// Wall time per point: (number of tendons, seconds, extrapolated).
    pub seconds: Vec<(f64, f64, bool)>,
}

/// The paper's Fig. 11: operations and wall time against the number of tendons, log scale,
/// two panels; extrapolated values are drawn hollow.
pub fn cost_plot(
    title: &str,
    series: &[CostSeries<'_>],
    png: Option<&Path>,
    svg: Option<&Path>,
) -> Result<()> {
    font_ready()?;
    let ops: Vec<(f64, f64, bool)> = series.iter().flat_map(|s| s.operations.clone()).collect();
    let secs: Vec<(f64, f64, bool)> = series.iter().flat_map(|s| s.seconds.clone()).collect();
    if ops.is_empty() && secs.is_empty() {
        return Err(Error::InvalidArgument("nothing to plot".into()));
    }
    if ops
        .iter()
        .chain(&secs)
        .any(|p| !(p.1 > 0.0 && p.1.is_finite()))
    {
        return Err(Error::InvalidArgument(
            "cost plot: every value must be positive and finite (log scale)".into(),
        ));
    }
    let size = (1100u32, 480u32);
    if let Some(path) = png {
        let tmp = path.with_extension("tmp.png");
        {
            let root = BitMapBackend::new(&tmp, size).into_drawing_area();
            draw_costs(&root, title, series, &ops, &secs).map_err(draw_failed)?;
            root.present()
                .map_err(|e| Error::io(&tmp, std::io::Error::other(format!("plot: {e}"))))?;
        }
        std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            Error::io(path, e)
        })?;
    }
    if let Some(path) = svg {
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
            draw_costs(&root, title, series, &ops, &secs).map_err(draw_failed)?;
            root.present().map_err(draw_failed)?;
        }
        write_atomic(path, |w| w.write_all(text.as_bytes()))?;
    }
    Ok(())
}

/// A cost panel: caption, axis label, points.
type Panel<'a> = (&'a str, &'a str, &'a [(f64, f64, bool)]);

fn draw_costs<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    series: &[CostSeries<'_>],
    ops: &[(f64, f64, bool)],
    secs: &[(f64, f64, bool)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let panels = root.split_evenly((1, 2));
    let panel_data: [Panel<'_>; 2] = [
        ("(a) operations", "operations", ops),
        ("(b) wall time", "time (s)", secs),
    ];
    for (pi, (panel, (name, ylabel, data))) in panels.iter().zip(panel_data).enumerate() {
        if data.is_empty() {
            continue;
        }
        let (x0, x1) = data
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.0), b.max(p.0))
            });
        let (y0, y1) = data
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        let (y0, y1) = (
            10f64.powf(y0.log10().floor()),
            10f64
                .powf(y1.log10().ceil())
                .max(10f64.powf(y0.log10().floor() + 1.0)),
        );
        let mut chart = ChartBuilder::on(panel)
            .caption(name, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d((x0 - 0.3)..(x1 + 0.3), (y0..y1).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("number of actuators n_u")
            .y_desc(ylabel)
            .x_labels((2 * (x1 - x0) as usize + 5).min(21))
            .x_label_formatter(&|x| {
                if (x - x.round()).abs() < 1e-6 {
                    format!("{x:.0}")
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .draw()?;
        for s in series {
            let c = RGBColor(s.color.0, s.color.1, s.color.2);
            let pts = if pi == 0 { &s.operations } else { &s.seconds };
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pts.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>(),
                    c,
                )))?
                .label(s.name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c));
            chart.draw_series(pts.iter().map(|p| {
                let style = if p.2 { c.stroke_width(2) } else { c.filled() };
                Circle::new((p.0, p.1), 5, style)
            }))?;
        }
        if pi == 0 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::UpperLeft)
                .draw()?;
        }
    }
    Ok(())
}
