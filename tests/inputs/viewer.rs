//! boundary.html opens in a browser with no network and no server and draws the surface:
//! headless Chromium (Debian's `chromium`, installed by scripts/install-deps.sh) takes a
//! screenshot of the page written for a sphere-like workspace, and the screenshot must show the
//! coloured surface (many saturated pixels), not a blank page or only the text panel.

use nalgebra::Vector3;
use softreach::nlp::solver::Outcome;
use softreach::workspace::boundary::{BoundaryPoint, PointKind, PointLabel, PointStart};
use softreach::workspace::output::write_surface_outputs;
use softreach::workspace::rays::sweep;
use softreach::workspace::surface::Surface;
use std::process::Command;

fn sphere_workspace() -> Vec<BoundaryPoint> {
    let c = Vector3::new(0.0, 0.0, 0.15);
    sweep(c, 0.5, 36, 6)
        .iter()
        .map(|r| {
            let p = c + Vector3::new(0.04 * r.dir.x, 0.05 * r.dir.y, 0.03 * r.dir.z);
            BoundaryPoint {
                index: r.index,
                kind: PointKind::Ray,
                label: PointLabel::Boundary,
                parent: r.index,
                theta_z: r.theta_z,
                theta_x: r.theta_x,
                v: r.v,
                p,
                u: vec![r.dir.x.abs() * 10.0, r.dir.y.abs() * 10.0],
                distance: (r.v - p).norm(),
                status: Some(Outcome::Converged),
                iterations: 1,
                residual: 0.0,
                wall_seconds: 0.0,
                start: PointStart::Warm,
                self_contact: r.index % 3 == 0,
            }
        })
        .collect()
}

#[test]
fn boundary_html_draws_the_surface_in_headless_chromium() {
    let dir = std::env::temp_dir().join(format!("softreach-viewer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let points = sphere_workspace();
    let surface = Surface::build(&points).unwrap();
    write_surface_outputs(&dir, &points, 2, Some(&surface)).unwrap();
    let html = dir.join("boundary.html");
    let text = std::fs::read_to_string(&html).unwrap();
    // Self-contained: no external scripts, styles or fetches.
    for needle in [
        "<script src",
        "<link",
        "src=\"http",
        "href=\"http",
        "@import",
    ] {
        assert!(
            !text.contains(needle),
            "boundary.html refers outside itself: {needle}"
        );
    }
    let shot = dir.join("shot.png");
    let out = Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--no-first-run",
            "--hide-scrollbars",
            "--window-size=900,700",
        ])
        .arg(format!("--user-data-dir={}", dir.join("profile").display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", html.display()))
        .output()
        .expect("chromium not found: run scripts/install-deps.sh (installs Debian's chromium)");
    assert!(
        shot.exists(),
        "no screenshot; chromium said: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decoder = png::Decoder::new(std::fs::File::open(&shot).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let px = &buf[..info.buffer_size()];
    let (w, h) = (info.width as usize, info.height as usize);
    // Saturated pixels right of the text panel (which ends at x ≈ 420): the shaded surface
    // in its colour ramp. The page background is white and the panel's text grey.
    let mut coloured = 0;
    for y in 0..h {
        for x in w / 2..w {
            let i = (y * w + x) * channels;
            let (r, g, b) = (px[i] as i32, px[i + 1] as i32, px[i + 2] as i32);
            if r.max(g).max(b) - r.min(g).min(b) > 60 {
                coloured += 1;
            }
        }
    }
    let share = coloured as f64 / (w / 2 * h) as f64;
    eprintln!(
        "{coloured} coloured pixels ({:.1} % of the right half)",
        100.0 * share
    );
    assert!(
        share > 0.03,
        "the 3D view looks empty: {:.2} % coloured",
        100.0 * share
    );
    std::fs::remove_dir_all(&dir).ok();
}
