//! `reach`, `compare` and `verify`: questions about one target and about stored boundaries.

use super::load;
use serde_json::json;
use softreach::error::Error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub(crate) fn cmd_reach(
    out: &mut String,
    path: &Path,
    target: &[f64],
    tol: f64,
    json: bool,
) -> Result<ExitCode, Error> {
    if target.len() != 3 || target.iter().any(|v| !v.is_finite()) {
        return Err(Error::Usage(
            "--target needs three finite numbers x,y,z (m)".into(),
        ));
    }
    if !(tol > 0.0 && tol.is_finite()) {
        return Err(Error::Usage("--tol must be a positive length in m".into()));
    }
    let (sc, model, _) = load(path)?;
    let v = nalgebra::Vector3::new(target[0], target[1], target[2]);
    let settings = softreach::workspace::run::boundary_settings(&sc, &model)?;
    let a = softreach::workspace::run::reach_with(&model, v, tol, sc.newton_settings(), &settings)?;
    if json {
        wln!(out, "{}", serde_json::to_string_pretty(&a).expect("json"));
    } else {
        wln!(
            out,
            "target        ({:.6}, {:.6}, {:.6}) m",
            a.target[0],
            a.target[1],
            a.target[2]
        );
        wln!(
            out,
            "reachable     {} (tolerance {:.1e} m)",
            if a.reachable { "yes" } else { "no" },
            a.tol
        );
        wln!(
            out,
            "closest       ({:.6}, {:.6}, {:.6}) m",
            a.closest[0],
            a.closest[1],
            a.closest[2]
        );
        wln!(out, "distance      {:.6e} m", a.distance);
        if model
            .actuators
            .iter()
            .all(|k| k.kind() == softreach::actuation::ActuatorKind::Tendon)
        {
            wln!(out, "tensions      {:?} N", a.u);
        } else {
            let inputs: Vec<String> = model
                .actuators
                .iter()
                .zip(&a.u)
                .map(|(k, v)| format!("{} {v} {}", k.name(), k.kind().unit()))
                .collect();
            wln!(out, "inputs        {}", inputs.join(", "));
        }
        wln!(
            out,
            "solver        {} ({} starts, residual {:.1e}, {:.2} s)",
            a.status,
            a.starts,
            a.residual,
            a.wall_seconds
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `--tol` of `compare` and `verify`: a finite length >= 0 (m).
fn check_tol(tol: f64) -> Result<(), Error> {
    if tol >= 0.0 && tol.is_finite() {
        Ok(())
    } else {
        Err(Error::Usage("--tol must be a length >= 0 in m".into()))
    }
}

pub(crate) fn cmd_compare(
    out: &mut String,
    a: &Path,
    b: &Path,
    tol: f64,
    json: bool,
) -> Result<ExitCode, Error> {
    use softreach::workspace::boundary::{compare, read_csv};
    check_tol(tol)?;
    let c = compare(&read_csv(a)?, &read_csv(b)?)?;
    let within = c.hausdorff <= tol;
    if json {
        let js = json!({ "a": a, "b": b, "tol": tol, "within": within, "comparison": c });
        wln!(out, "{}", serde_json::to_string_pretty(&js).expect("json"));
    } else {
        wln!(
            out,
            "points        {} vs {} boundary points ({} rows matched by index)",
            c.n_a,
            c.n_b,
            c.matched_rows
        );
        wln!(
            out,
            "hausdorff     {:.6e} m (a->b {:.6e}, b->a {:.6e})",
            c.hausdorff,
            c.a_to_b_max,
            c.b_to_a_max
        );
        wln!(out, "mean nearest  {:.6e} m", c.mean_nearest);
        wln!(
            out,
            "per row       max {:.6e} m{}",
            c.per_row_max,
            c.per_row_worst
                .map(|i| format!(" at row {i}"))
                .unwrap_or_default()
        );
        wln!(
            out,
            "verdict       {} tolerance {:.1e} m",
            if within { "within" } else { "OUTSIDE" },
            tol
        );
    }
    Ok(if within {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

pub(crate) fn cmd_verify(
    out: &mut String,
    boundary: &Path,
    clouds: &[PathBuf],
    tol: f64,
    json: bool,
) -> Result<ExitCode, Error> {
    check_tol(tol)?;
    let c = softreach::workspace::certificate::verify_files_all(boundary, clouds, tol)?;
    let differ: Vec<(&PathBuf, (String, String))> = clouds
        .iter()
        .filter_map(|f| {
            softreach::workspace::certificate::models_differ(boundary, f).map(|d| (f, d))
        })
        .collect();
    if json {
        let mut js = json!({
            "boundary": boundary,
            "clouds": clouds,
            "passed": c.passes(),
            "check": c,
            "models_differ": !differ.is_empty(),
        });
        if let [one] = clouds {
            js["cloud"] = json!(one);
        }
        wln!(out, "{}", serde_json::to_string_pretty(&js).expect("json"));
    } else {
        for (f, (b, c)) in &differ {
            let which = if clouds.len() > 1 {
                format!("the cloud {}", f.display())
            } else {
                "the cloud".to_string()
            };
            wln!(
                out,
                "note          the boundary and {which} come from different models (their \
                 summary.json files): {b} against {c}; the check compares tip positions only"
            );
        }
        let files = if clouds.len() > 1 {
            format!(" (from {} files)", clouds.len())
        } else {
            String::new()
        };
        wln!(
            out,
            "checked       {} boundary rows against {} cloud points{files}",
            c.checked,
            c.against
        );
        wln!(
            out,
            "beaten        {} rows (a cloud point closer to the target by more than {:.1e} m)",
            c.violations,
            c.tol
        );
        wln!(
            out,
            "worst         min_w |w - v| - d = {:.6e} m{}",
            c.worst,
            c.worst_row
                .map(|r| format!(" at row {r}"))
                .unwrap_or_default()
        );
        if !c.passes() {
            wln!(out, "rows          {:?}", c.violating_rows);
            wln!(out, "rays          {:?}", c.violating_rays);
        }
        wln!(
            out,
            "verdict       {}",
            if c.passes() {
                "every ray holds"
            } else {
                "BEATEN"
            }
        );
    }
    Ok(if c.passes() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
