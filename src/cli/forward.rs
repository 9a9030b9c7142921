//! `forward` and `report`: the forward method, and the validation report with Fig. 11.

use super::load;
use crate::STOP;
use softreach::error::Error;
use softreach::scenario::Scenario;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub(crate) fn cmd_forward(
    out: &mut String,
    path: &Path,
    dir: &Path,
    (nd, samples, sequence, seed): (
        usize,
        Option<usize>,
        softreach::forward::sequence::Sequence,
        u64,
    ),
    threads: Option<usize>,
    far_step: f64,
    resume: bool,
) -> Result<ExitCode, Error> {
    use softreach::forward::{ForwardSettings, TensionSet};
    use softreach::workspace::forward_job::ForwardJob;
    let (sc, model, _) = load(path)?;
    let tensions = match samples {
        Some(count) => TensionSet::samples(sequence, count, seed),
        None => TensionSet::Grid { n_d: nd },
    };
    let mut settings = ForwardSettings::for_scenario(tensions, &sc);
    settings.threads = threads;
    settings.chord.far_step = far_step;
    // Every option that changes the points (not --threads, which does not).
    let resume_command = format!(
        "softreach forward {} -o {} {} --resume",
        super::shell_word(&path.display().to_string()),
        super::shell_word(&dir.display().to_string()),
        match samples {
            Some(n) => format!(
                "--samples {n} --sequence {} --seed {seed}",
                sequence.as_str()
            ),
            None => format!("--nd {nd}"),
        } + &if softreach::forward::chord::is_default_far_step(&far_step) {
            String::new()
        } else {
            format!(" --far-step {far_step}")
        }
    );
    let mut progress = softreach::io::progress::Progress::new("forward");
    let run = ForwardJob::new(&sc, &model, settings)
        .out_dir(dir)
        .resume(resume)
        .resume_command(resume_command.clone())
        .run(&STOP, |done, total| progress.update(done, total, 0))?;
    progress.finish();
    let s = &run.summary;
    wln!(out, "scenario      {}", path.display());
    wln!(out, "free dofs     {}", model.n_free);
    let sm = &s.sampling;
    let (n, seed) = (sm.samples.unwrap_or(0), sm.seed.unwrap_or(0));
    wln!(
        out,
        "inputs        {}",
        match sm.kind {
            "grid" => format!(
                "a grid of {} values per actuator ({} vectors)",
                sm.nd.unwrap_or(0),
                s.planned_points
            ),
            "random" => format!("{n} uniform random vectors, seed {seed}"),
            "sobol" =>
                format!("the first {n} points of the Owen-scrambled Sobol sequence, seed {seed}"),
            "halton" => format!(
                "the first {n} points of the Halton sequence with random digit permutations, seed {seed}"
            ),
            other => format!("{other} ({} vectors)", s.planned_points),
        }
    );
    wln!(
        out,
        "points        {} ({} converged, {} failed){}",
        s.points,
        s.converged,
        s.failures,
        if s.settings.exclude_self_contact {
            format!(
                "; {} excluded: the body passes through itself ([solver] self_contact = \"exclude\")",
                s.excluded
            )
        } else {
            String::new()
        }
    );
    if s.kept > 0 {
        wln!(
            out,
            "resumed       {} points kept from the interrupted run, {} solved now",
            s.kept,
            s.points - s.kept
        );
    }
    wln!(
        out,
        "work          {} linear solves ({:.2} per point), {} factorizations, solved by {:?}",
        s.counters.iterations,
        s.mean_iterations,
        s.factorizations,
        s.solved_by
    );
    if s.points > s.kept {
        wln!(
            out,
            "wall time     {:.2} s ({:.2} ms per point) on {} threads",
            s.wall_seconds,
            1e3 * s.seconds_per_point,
            s.threads
        );
    } else {
        wln!(
            out,
            "wall time     {:.2} s on {} threads, no point finished",
            s.wall_seconds,
            s.threads
        );
    }
    wln!(
        out,
        "wrote         {}/{{forward.csv, forward.vtp, summary.json}}",
        dir.display()
    );
    if s.interrupted {
        eprintln!(
            "interrupted: {} of {} points done and saved in {}; continue with\n  {resume_command}",
            s.points,
            s.planned_points,
            dir.display()
        );
        return Ok(ExitCode::from(130));
    }
    if s.failures > 0 {
        return Ok(ExitCode::from(4));
    }
    Ok(ExitCode::SUCCESS)
}

pub(crate) fn cmd_report(
    out: &mut String,
    path: &Path,
    dir: &Path,
    opts: &softreach::report::pipeline::ReportOptions,
) -> Result<ExitCode, Error> {
    let sc = Scenario::load(path)?;
    let run = softreach::report::pipeline::run_report(&sc, dir, opts)?;
    let r = &run.report;
    let e = &r.enclosure;
    wln!(out, "scenario      {}", path.display());
    wln!(
        out,
        "inputs        {} ({}), {} ({})",
        r.boundary_file.display(),
        if run.ran_boundary { "computed" } else { "read" },
        r.forward_file.display(),
        if run.ran_forward { "computed" } else { "read" }
    );
    for n in &r.notes {
        wln!(out, "note          {n}");
    }
    wln!(
        out,
        "points        {} boundary ({} failed), {} cloud ({} failed)",
        r.boundary_points,
        r.boundary_failures,
        r.cloud_points,
        r.cloud_failures
    );
    wln!(
        out,
        "enclosure     {} along {} ray directions: worst violation {:.3e} m (tol {:.1e} m), plain h_F - h_B {:.3e} m",
        if e.passed { "passes" } else { "FAILS" },
        e.directions,
        e.worst_violation,
        e.tol,
        e.worst_plain
    );
    let per_ray = r.closest_point.as_ref().is_none_or(|c| c.passes());
    if let Some(k) = &r.closest_point {
        wln!(
            out,
            "per ray       {}: {} of {} rows beaten by a cloud point (tol {:.1e} m), worst excess {:.3} mm{}",
            if k.passes() { "holds" } else { "FAILS" },
            k.violations,
            k.checked,
            k.tol,
            -k.worst.min(0.0) * 1e3,
            if k.passes() {
                String::new()
            } else {
                format!(", rays {:?}", k.violating_rays)
            }
        );
    }
    wln!(
        out,
        "distance      boundary to cloud: max {:.3e} m, mean {:.3e} m",
        r.distances.max,
        r.distances.mean
    );
    let c = &r.costs;
    let secs = |m: &softreach::report::MethodCost| match m.seconds {
        Some(s) if m.extrapolated => format!(
            "~{s:.3e} s (extrapolated from {} ops)",
            m.measured_operations
        ),
        Some(s) => format!("{s:.1} s"),
        None => "not measured".into(),
    };
    wln!(
        out,
        "forward       {:.0e} operations, {}",
        c.forward.operations,
        secs(&c.forward)
    );
    wln!(
        out,
        "optimization  {:.0} operations, {}",
        c.optimization.operations,
        secs(&c.optimization)
    );
    let cm3 = |v: Option<f64>| v.map_or("-".into(), |v| format!("{:.3} cm³", v * 1e6));
    if let Some(su) = &r.surface {
        wln!(
            out,
            "volume        boundary surface {} (curved {}, area {:.3} cm², {} folded triangles); convex hull of the boundary {}, of the cloud {}",
            cm3(Some(su.volume)),
            cm3(Some(su.curved_volume)),
            su.area_cm2,
            su.folded_triangles,
            cm3(su.hull_volume),
            cm3(r.cloud_hull_volume)
        );
    } else {
        wln!(
            out,
            "volume        no boundary surface (not a full sweep); convex hull of the cloud {}",
            cm3(r.cloud_hull_volume)
        );
    }
    wln!(
        out,
        "wrote         {}/{{report.md, report.json, overlay.png, overlay.svg}}",
        dir.display()
    );
    if r.cloud_failures > 0 || r.boundary_failures > 0 {
        return Ok(ExitCode::from(4));
    }
    Ok(if e.passed && per_ray {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

pub(crate) fn cmd_fig11(
    out: &mut String,
    dir: &Path,
    reports: &[PathBuf],
) -> Result<ExitCode, Error> {
    let rows = softreach::report::write_fig11(dir, reports)?;
    for r in &rows {
        wln!(
            out,
            "n_u = {}     forward {:.0e} ops, optimization {:.0} ops",
            r.n_u,
            r.forward.operations,
            r.optimization.operations
        );
    }
    wln!(
        out,
        "wrote         {}/{{fig11.png, fig11.svg, costs.md}}",
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}
