//! `boundary` (with `--resume`, `--shard`, `--jobs`), `merge` and `surface`: the run goes
//! through the library's `BoundaryJob`; this file parses, prints and picks exit codes.

use crate::STOP;
use serde_json::json;
use softreach::error::Error;
use softreach::scenario::Scenario;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// The command that resumes this boundary run: the scenario, the folder and every option that
/// changes the rows (not `--threads`, which does not), e.g. `softreach boundary
/// scenarios/trunk-small.toml -o out --n-z 24 --solver full --resume`.
fn boundary_resume_command(
    path: &Path,
    dir: &Path,
    (n_z, n_x): (Option<usize>, Option<usize>),
    options: &softreach::workspace::run::RunOptions,
    mirror: bool,
) -> String {
    use super::shell_word;
    let mut cmd = format!(
        "softreach boundary {} -o {}",
        shell_word(&path.display().to_string()),
        shell_word(&dir.display().to_string())
    );
    if let Some(n) = n_z {
        cmd += &format!(" --n-z {n}");
    }
    if let Some(n) = n_x {
        cmd += &format!(" --n-x {n}");
    }
    // Options at their defaults are left out (the library's defaults, which clap's are).
    if options.solver != Default::default() {
        cmd += &format!(" --solver {}", options.solver.as_str());
    }
    if options.kkt != Default::default() {
        cmd += &format!(" --kkt {}", options.kkt.as_str());
    }
    if !mirror {
        cmd += " --no-mirror";
    }
    cmd + " --resume"
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn cmd_boundary(
    out: &mut String,
    path: &Path,
    dir: &Path,
    n_z: Option<usize>,
    n_x: Option<usize>,
    (solver, kkt): (&str, &str),
    (threads, resume, mirror): (Option<usize>, bool, bool),
) -> Result<ExitCode, Error> {
    use softreach::io::progress::Progress;
    use softreach::workspace::job::BoundaryJob;
    use softreach::workspace::run::{RunOptions, SolverKind};
    let kind: SolverKind = solver.parse()?;
    let threads = kind.threads(threads, "--threads")?;
    let options = RunOptions {
        solver: kind,
        threads,
        kkt: kkt.parse()?,
    };
    let t0 = Instant::now();
    let mut sc = boundary_scenario(path, n_z, n_x)?;
    sc.spec.rays.mirror &= mirror;
    let (model, _) = sc.build_model()?;
    let mut progress = Progress::new("boundary");
    let resume_command = boundary_resume_command(path, dir, (n_z, n_x), &options, mirror);
    let outcome = BoundaryJob::new(&sc, &model, options)
        .out_dir(dir)
        .resume(resume)
        .resume_command(resume_command.clone())
        .run(&STOP, |p| {
            progress.update_solves(p.done, p.planned, p.failed, p.solved, p.left)
        })?;
    progress.finish();
    let run = &outcome.run;
    let interrupted = outcome.interrupted();
    let surface = outcome.surface_stats().cloned();
    let s = &run.summary;
    wln!(out, "scenario      {}", path.display());
    wln!(out, "free dofs     {}", model.n_free);
    wln!(
        out,
        "solves        {} rays + {} gap points ({} gaps, r = {:.3e} m){}",
        s.operations.rays,
        s.operations.gap_solves,
        s.counters.gaps,
        s.gap_threshold.unwrap_or(f64::NAN),
        copies_note(s)
    );
    let excluded = if s.counters.excluded > 0 {
        format!(
            ", {} excluded (the body passes through itself; [solver] self_contact = \"exclude\")",
            s.counters.excluded
        )
    } else {
        String::new()
    };
    wln!(
        out,
        "labels        {} boundary, {} interior, {} failed{excluded}",
        s.counters.boundary,
        s.counters.interior,
        s.counters.failed
    );
    if s.self_contact > 0 && s.counters.excluded < s.self_contact {
        wln!(
            out,
            "self-contact  {} rows: the body passes through itself there (no contact forces in \
             the model; the boundary.csv column self_contact marks them)",
            s.self_contact
        );
        log::warn!(
            "{} boundary rows are unphysical: the deformed body passes through itself",
            s.self_contact
        );
    }
    wln!(
        out,
        "solver        {} ({}), {} thread(s)",
        s.solver,
        s.solver_description,
        s.threads
    );
    wln!(
        out,
        "iterations    {} ({:.1} per solve); {} warm, {} cold, {} cold retries",
        s.counters.ipopt_iterations,
        s.mean_iterations,
        s.counters.warm_starts,
        s.counters.cold_starts,
        s.counters.cold_retries
    );
    if let Some(f) = s.factorizations {
        wln!(
            out,
            "equilibria    {} ({} factorizations, {:.2} per solve)",
            s.equilibria.unwrap_or(0),
            f,
            f as f64 / s.operations.total.max(1) as f64
        );
    }
    if let Some(k) = s.kkt.filter(|k| k.structured + k.fallback > 0) {
        wln!(
            out,
            "KKT systems   {} factorized by the structured solver ({} with indefinite K), {} by \
             MUMPS; {} solves",
            k.structured,
            k.indefinite,
            k.fallback,
            k.solves
        );
    }
    if s.operations.total > 0 {
        wln!(
            out,
            "wall time     {:.2} s ({:.3} s per solve)",
            t0.elapsed().as_secs_f64(),
            s.seconds_per_solve
        );
    } else {
        wln!(out, "wall time     {:.2} s", t0.elapsed().as_secs_f64());
    }
    Ok(finish(out, dir, s, surface.as_ref(), interrupted, || {
        eprintln!(
            "interrupted: {} of {} planned solves done and saved in {}; continue with\n  {resume_command}",
            run.points.len(),
            outcome.planned(),
            dir.display(),
        )
    }))
}

/// The end of a boundary run's report, shared by `boundary` and `merge`: the certificate and
/// the surface, then the exit code: 130 when `interrupted` (after `on_interrupt` said how to
/// go on), 4 when points failed or the certificate finds one beaten, else 0.
fn finish(
    out: &mut String,
    dir: &Path,
    s: &softreach::workspace::run::BoundarySummary,
    surface: Option<&softreach::workspace::surface::SurfaceStats>,
    interrupted: bool,
    on_interrupt: impl FnOnce(),
) -> ExitCode {
    let certified = print_certificate(out, s);
    print_surface(out, dir, surface);
    if interrupted {
        on_interrupt();
        return ExitCode::from(130);
    }
    if s.counters.failed > 0 || !certified {
        return ExitCode::from(4);
    }
    ExitCode::SUCCESS
}

/// Print the seeding, the neighbour passes and the optimality certificate of a boundary run;
/// warn (naming the rays) when a point is beaten. Returns whether the certificate holds.
pub(crate) fn print_certificate(
    out: &mut String,
    s: &softreach::workspace::run::BoundarySummary,
) -> bool {
    let c = &s.counters;
    if s.interrupted && s.seeding.planned == 0 && s.seeding.seeds == 0 && s.operations.total == 0 {
        wln!(out, "seeds         none (stopped before they were solved)");
    } else {
        let layout = match s.seeding.kind {
            softreach::scenario::SeedKind::Grid => {
                format!("{}^{} grid", s.seeding.n_d, s.mesh.actuators)
            }
            softreach::scenario::SeedKind::Sobol => format!(
                "{} Sobol points and {} corners",
                s.seeding.count,
                s.mesh.actuators + 1
            ),
        };
        wln!(
            out,
            "seeds         {} equilibria ({layout}{}) in {:.2} s; {} re-solves from seeds ({} won, {:.2} s)",
            s.seeding.seeds,
            if s.seeding.excluded > 0 {
                format!(", {} excluded for self-contact", s.seeding.excluded)
            } else {
                String::new()
            },
            s.seeding.seconds,
            c.seed_resolves,
            c.seed_wins,
            c.seed_resolve_seconds
        );
    }
    let rounds: Vec<String> = s
        .pass_rounds
        .iter()
        .map(|r| format!("{} {}: {}/{}", r.after, r.round, r.improved, r.resolved))
        .collect();
    wln!(
        out,
        "neighbours    {} re-solves, {} improved, {:.2} s (rounds, improved/solved: {})",
        c.neighbour_resolves,
        c.neighbour_wins,
        c.neighbour_seconds,
        if rounds.is_empty() {
            "none".to_string()
        } else {
            rounds.join(", ")
        }
    );
    let k = &s.certificate;
    wln!(
        out,
        "certificate   {} of {} points beaten by another point or seed (tolerance {:.1e} m); worst min_w |w - v| - d = {:.3e} m",
        k.violations,
        k.checked,
        k.tol,
        k.worst
    );
    if !k.passes() {
        eprintln!(
            "warning: {} points are not the closest point to their target (worst by {:.3e} m); rays {:?}",
            k.violations, -k.worst, k.violating_rays
        );
    }
    k.passes()
}

/// Load a scenario with the `boundary` overrides applied.
pub(crate) fn boundary_scenario(
    path: &Path,
    n_z: Option<usize>,
    n_x: Option<usize>,
) -> Result<Scenario, Error> {
    let mut sc = Scenario::load(path)?;
    softreach::workspace::job::set_ray_counts(&mut sc, n_z, n_x)
        .map_err(|e| Error::Usage(format!("--n-z / --n-x: {e}")))?;
    Ok(sc)
}

pub(crate) fn cmd_shard(
    out: &mut String,
    path: &Path,
    dir: &Path,
    n_z: Option<usize>,
    n_x: Option<usize>,
    (solver, kkt): (&str, &str),
    shard: &str,
) -> Result<ExitCode, Error> {
    use softreach::io::progress::Progress;
    use softreach::workspace::boundary::write_csv;
    use softreach::workspace::run::{
        RunOptions, SolverKind, boundary_settings, run_boundary_shard, run_fingerprint,
    };
    let bad = || Error::Usage(format!("--shard {shard}: expected I/N with 0 <= I < N"));
    let (i, n) = shard.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (i.parse().map_err(|_| bad())?, n.parse().map_err(|_| bad())?);
    if n == 0 || i >= n {
        return Err(bad());
    }
    let kind: SolverKind = solver.parse()?;
    let options = RunOptions {
        solver: kind,
        kkt: kkt.parse()?,
        ..RunOptions::default()
    };
    let sc = boundary_scenario(path, n_z, n_x)?;
    let (model, _) = sc.build_model()?;
    let settings = boundary_settings(&sc, &model).map_err(|e| sc.locate(e))?;
    let fingerprint = run_fingerprint(&sc, &settings, options)?;
    let (nz, nx) = (settings.n_z, settings.n_x);
    let mut progress = Progress::new(&format!("shard {i}/{n}"));
    let mut failed = 0;
    let run = run_boundary_shard(
        &sc,
        &model,
        settings,
        options,
        (i, n),
        &STOP,
        |done, planned, p| {
            failed += usize::from(p.label.as_str() == "failed");
            progress.update(done, planned, failed);
        },
    )?;
    progress.finish();
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write_csv(&dir.join("boundary.csv"), &run.points, model.n_actuators())?;
    let abs = std::fs::canonicalize(path).map_err(|e| Error::io(path, e))?;
    let meta = json!({
        "fingerprint": fingerprint,
        "shard": i,
        "shards": n,
        "scenario": abs,
        "n_z": nz,
        "n_x": nx,
        "solver": kind.as_str(),
        "kkt": options.kkt.as_str(),
        "rows": run.points.len(),
        "complete": !run.summary.interrupted,
    });
    softreach::io::atomic::write_atomic(&dir.join("shard.json"), |w| writeln!(w, "{meta:#}"))?;
    wln!(
        out,
        "shard         {i}/{n} of {} ({} rays)",
        abs.display(),
        run.points.len()
    );
    wln!(
        out,
        "wrote         {}/{{boundary.csv, shard.json}}",
        dir.display()
    );
    if run.summary.interrupted {
        eprintln!("interrupted: shard {i}/{n} is incomplete; run it again");
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn cmd_jobs(
    out: &mut String,
    path: &Path,
    dir: &Path,
    n_z: Option<usize>,
    n_x: Option<usize>,
    (solver, kkt): (&str, &str),
    jobs: usize,
    threads: Option<usize>,
) -> Result<ExitCode, Error> {
    if jobs == 0 {
        return Err(Error::Usage("--jobs must be at least 1".into()));
    }
    // Check the inputs once here, before starting any worker.
    let sc = boundary_scenario(path, n_z, n_x)?;
    let (model, _) = sc.build_model()?;
    softreach::workspace::run::boundary_settings(&sc, &model).map_err(|e| sc.locate(e))?;
    let exe = std::env::current_exe().map_err(|e| Error::io("softreach executable", e))?;
    let shards_dir = dir.join("shards");
    let mut children = Vec::new();
    for k in 0..jobs {
        let sd = shards_dir.join(k.to_string());
        let mut cmd = std::process::Command::new(&exe);
        cmd.arg("boundary")
            .arg(path)
            .arg("-o")
            .arg(&sd)
            .arg("--solver")
            .arg(solver)
            .arg("--kkt")
            .arg(kkt)
            .arg("--shard")
            .arg(format!("{k}/{jobs}"));
        if let Some(n) = n_z {
            cmd.arg("--n-z").arg(n.to_string());
        }
        if let Some(n) = n_x {
            cmd.arg("--n-x").arg(n.to_string());
        }
        cmd.stdout(std::process::Stdio::null());
        let child = cmd.spawn().map_err(|e| Error::io(&exe, e))?;
        children.push((k, sd, child));
    }
    let mut failed = Vec::new();
    let mut dirs = Vec::new();
    for (k, sd, mut child) in children {
        let status = child.wait().map_err(|e| Error::io(&exe, e))?;
        if !status.success() {
            failed.push(format!("worker {k} ({status})"));
        }
        dirs.push(sd);
    }
    if !failed.is_empty() {
        return Err(Error::Optimizer(format!(
            "{} failed; their finished rays are in {}/<k>; rerun the command",
            failed.join(", "),
            shards_dir.display()
        )));
    }
    let code = cmd_merge(out, &dirs, dir, threads)?;
    if code == ExitCode::SUCCESS {
        let _ = std::fs::remove_dir_all(&shards_dir);
    }
    Ok(code)
}

pub(crate) fn cmd_merge(
    out: &mut String,
    dirs: &[PathBuf],
    dir: &Path,
    threads: Option<usize>,
) -> Result<ExitCode, Error> {
    use softreach::workspace::boundary::read_points;
    use softreach::workspace::run::{
        RunOptions, SolverKind, boundary_settings, merge_shards, run_fingerprint,
        write_boundary_outputs,
    };
    let t0 = Instant::now();
    let mut metas = Vec::new();
    for d in dirs {
        let f = d.join("shard.json");
        let text = std::fs::read_to_string(&f).map_err(|e| Error::io(&f, e))?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| Error::InvalidArgument(format!("{}: {e}", f.display())))?;
        if v["complete"].as_bool() != Some(true) {
            return Err(Error::InvalidArgument(format!(
                "{}: shard {} is incomplete; run it again first",
                f.display(),
                v["shard"]
            )));
        }
        metas.push((d.clone(), v));
    }
    let first = &metas[0].1;
    let n = first["shards"].as_u64().unwrap_or(0) as usize;
    let mut seen = vec![false; n];
    for (d, v) in &metas {
        if v["fingerprint"] != first["fingerprint"] || v["shards"] != first["shards"] {
            return Err(Error::Usage(format!(
                "{} is a shard of another sweep (fingerprint or shard count differ)",
                d.display()
            )));
        }
        let k = v["shard"].as_u64().unwrap_or(u64::MAX) as usize;
        if k >= n || std::mem::replace(&mut seen[k], true) {
            return Err(Error::Usage(format!(
                "{}: shard {k} given twice or out of range",
                d.display()
            )));
        }
    }
    if let Some(k) = seen.iter().position(|s| !s) {
        return Err(Error::Usage(format!("shard {k}/{n} is missing")));
    }
    let path = PathBuf::from(first["scenario"].as_str().unwrap_or_default());
    let kind: SolverKind = first["solver"].as_str().unwrap_or_default().parse()?;
    let threads = threads.unwrap_or_else(softreach::cores);
    let options = RunOptions {
        solver: kind,
        threads: if kind == SolverKind::Full { 1 } else { threads },
        kkt: first["kkt"].as_str().unwrap_or("structured").parse()?,
    };
    let sc = boundary_scenario(
        &path,
        first["n_z"].as_u64().map(|v| v as usize),
        first["n_x"].as_u64().map(|v| v as usize),
    )?;
    let (model, _) = sc.build_model()?;
    let settings = boundary_settings(&sc, &model).map_err(|e| sc.locate(e))?;
    if run_fingerprint(&sc, &settings, options)?
        != first["fingerprint"].as_str().unwrap_or_default()
    {
        return Err(Error::InvalidArgument(format!(
            "{} or its mesh changed since the shards were solved; solve them again",
            path.display()
        )));
    }
    let shards: Vec<_> = metas
        .iter()
        .map(|(d, _)| read_points(&d.join("boundary.csv"), model.n_actuators()))
        .collect::<Result<_, _>>()?;
    let mut progress = softreach::io::progress::Progress::new("merge (gaps)");
    let run = merge_shards(&sc, &model, settings, options, &shards, &STOP, |d, p, _| {
        progress.update(d, p, 0)
    })?;
    progress.finish();
    let surface = write_boundary_outputs(dir, &run, model.n_actuators())?;
    let s = &run.summary;
    wln!(out, "merged        {n} shards of {}", path.display());
    wln!(
        out,
        "solves        {} rays + {} gap points ({} gaps{}); {} boundary, {} interior, {} failed",
        s.operations.rays,
        s.operations.gap_solves,
        s.counters.gaps,
        copies_note(s),
        s.counters.boundary,
        s.counters.interior,
        s.counters.failed
    );
    wln!(
        out,
        "wall time     {:.2} s (merge and gaps)",
        t0.elapsed().as_secs_f64()
    );
    Ok(finish(out, dir, s, surface.as_ref(), s.interrupted, || {
        eprintln!("interrupted while filling gaps; run merge again")
    }))
}

/// The surface's numbers and where the files are.
pub(crate) fn print_surface(
    out: &mut String,
    dir: &Path,
    surface: Option<&softreach::workspace::surface::SurfaceStats>,
) {
    use softreach::workspace::output::{SURFACE_FILES, summary_lines};
    match surface {
        Some(st) => {
            for l in summary_lines(st) {
                wln!(out, "{l}");
            }
        }
        None => wln!(
            out,
            "surface       none (the points are not a full n_z x n_x sweep of n_z >= 4, n_x >= 2)"
        ),
    }
    // Without a surface there is no .stl or .ply, and without points no plot.
    let files: Vec<&str> = SURFACE_FILES
        .iter()
        .copied()
        .filter(|f| dir.join(f).exists())
        .collect();
    wln!(
        out,
        "wrote         {}/{{boundary.csv, summary.json, {}}}",
        dir.display(),
        files.join(", ")
    );
}

pub(crate) fn cmd_surface(
    out: &mut String,
    csv: &Path,
    dir: &Path,
    json: bool,
) -> Result<ExitCode, Error> {
    use softreach::workspace::boundary::read_boundary;
    use softreach::workspace::output::{SURFACE_FILES, summary_lines, write_surface_outputs};
    use softreach::workspace::surface::Surface;
    let (points, n_u) = read_boundary(csv)?;
    let surface = Surface::build(&points)?;
    write_surface_outputs(dir, &points, n_u, Some(&surface))?;
    let js = json!({ "boundary": csv, "surface": surface.stats });
    let text = serde_json::to_string_pretty(&js).expect("json");
    softreach::io::atomic::write_atomic(&dir.join("surface.json"), |w| {
        w.write_all(text.as_bytes())
    })?;
    if json {
        wln!(out, "{text}");
    } else {
        wln!(
            out,
            "boundary      {} ({} rows)",
            csv.display(),
            points.len()
        );
        for l in summary_lines(&surface.stats) {
            wln!(out, "{l}");
        }
        wln!(
            out,
            "wrote         {}/{{surface.json, {}}}",
            dir.display(),
            SURFACE_FILES.join(", ")
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// "; N rays copied from their mirror images; M gap points copied from K gaps that repeat or
/// mirror another", the parts that apply (else empty).
fn copies_note(s: &softreach::workspace::run::BoundarySummary) -> String {
    let mut out = String::new();
    let rays = s.operations.ray_copies;
    if rays > 0 {
        out += &format!(
            "; {rays} more ray{} copied from {} mirror image{}",
            if rays == 1 { "" } else { "s" },
            if rays == 1 { "its" } else { "their" },
            if rays == 1 { "" } else { "s" }
        );
    }
    if s.operations.gap_copies > 0 {
        let gaps = s.operations.gap_copies / s.rays.gap_samples.max(1);
        out += &format!(
            "; {} more gap points copied from {gaps} gap{} that repeat{} or mirror{} another",
            s.operations.gap_copies,
            if gaps == 1 { "" } else { "s" },
            if gaps == 1 { "s" } else { "" },
            if gaps == 1 { "s" } else { "" }
        );
    }
    out
}
