//! `reach`, `compare` and `verify`: questions about one target and about stored boundaries.

use super::load;
use serde_json::json;
use softreach::error::Error;
use std::fmt::Write as _;
use std::path::Path;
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
    cloud: &Path,
    tol: f64,
    json: bool,
) -> Result<ExitCode, Error> {
    check_tol(tol)?;
    let c = softreach::workspace::certificate::verify_files(boundary, cloud, tol)?;
    let differ = models_differ(boundary, cloud);
    if json {
        let js = json!({
            "boundary": boundary,
            "cloud": cloud,
            "passed": c.passes(),
            "check": c,
            "models_differ": differ.is_some(),
        });
        wln!(out, "{}", serde_json::to_string_pretty(&js).expect("json"));
    } else {
        if let Some(note) = &differ {
            wln!(out, "{note}");
        }
        wln!(
            out,
            "checked       {} boundary rows against {} cloud points",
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

/// The model a result file came from, as its folder's `summary.json` describes it: the
/// mesh's size and the actuators' kinds, names and ranges (`None` when there is no
/// readable summary beside the file, as for a hand-made CSV).
fn model_of(csv: &Path) -> Option<(serde_json::Value, String)> {
    let summary = csv.with_file_name("summary.json");
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).ok()?).ok()?;
    let mesh = js.get("mesh")?;
    let key = json!({
        "nodes": mesh.get("nodes"),
        "tets": mesh.get("tets"),
        "free_dofs": mesh.get("free_dofs"),
        "inputs": mesh.get("inputs"),
    });
    let inputs = mesh
        .get("inputs")
        .and_then(|v| v.as_array())
        .map_or(0, |a| a.len());
    let text = format!(
        "{} ({} free dofs, {} actuators)",
        js.get("scenario")
            .and_then(|v| v.as_str())
            .unwrap_or("an unnamed scenario"),
        mesh.get("free_dofs").map_or("?".into(), |v| v.to_string()),
        inputs
    );
    Some((key, text))
}

/// A note when the boundary and the cloud come from different models (their summaries'
/// meshes or actuators differ). Comparing two robots can be deliberate (one workspace inside
/// another), so this is said, not refused: the check compares tip positions only. The
/// summaries do not record the material, so two runs of one mesh with different materials
/// are not told apart.
fn models_differ(boundary: &Path, cloud: &Path) -> Option<String> {
    let (a, ta) = model_of(boundary)?;
    let (b, tb) = model_of(cloud)?;
    (a != b).then(|| {
        format!(
            "note          the boundary and the cloud come from different models (their \
             summary.json files): {ta} against {tb}; the check compares tip positions only"
        )
    })
}
