//! `softreach` command line: parse arguments, set up logging, call the library, map errors to
//! exit codes (0 success, 1 failure of a computation, 2 bad input, 3 no equilibrium found).

use clap::{Parser, Subcommand};
use serde_json::json;
use softreach::error::Error;
use softreach::fem::model::Model;
use softreach::io::vtu::{CellField, PointField, write_vtu};
use softreach::mesh::Order;
use softreach::mesh::quality::{quality_stats, radius_ratio};
use softreach::scenario::Scenario;
use softreach::statics::{Start, StaticSolver};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Append a line to the command's output buffer (printed at the end; a closed pipe is not an
/// error, so `softreach ... | head` works).
macro_rules! wln {
    ($o:expr, $($t:tt)*) => {{
        let _ = writeln!($o, $($t)*);
    }};
}

fn emit(out: &str) {
    let mut so = std::io::stdout().lock();
    let _ = so.write_all(out.as_bytes()).and_then(|_| so.flush());
}

#[derive(Parser)]
#[command(
    name = "softreach",
    version,
    about = "Reachable workspace of tendon-driven soft robots (static FEM)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve the static equilibrium at given tendon tensions.
    Solve {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Tensions in N, comma separated, one per tendon (default: all zero).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        u: Option<Vec<f64>>,
        /// Print a JSON object instead of text.
        #[arg(long)]
        json: bool,
        /// Write the deformed mesh with displacement and stress fields (ParaView .vtu).
        #[arg(long)]
        vtu: Option<PathBuf>,
    },
    /// Estimate the exterior boundary of the tip's workspace (the paper's Algorithm 1).
    Boundary {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output folder: boundary.csv, summary.json, boundary.vtp, boundary.png, boundary.svg.
        #[arg(short, long)]
        out: PathBuf,
        /// Override [rays] n_z (rays per great circle).
        #[arg(long)]
        n_z: Option<usize>,
        /// Override [rays] n_x (number of great circles).
        #[arg(long)]
        n_x: Option<usize>,
        /// Ray solver: reduced (equilibrium eliminated, projected Newton in the tensions;
        /// default) or full (the paper's (u, q) program through Ipopt).
        #[arg(long, default_value = "reduced")]
        solver: String,
        /// Who factorizes the full-space solver's KKT systems: structured (an exact
        /// elimination on the stiffness matrix, one sparse Cholesky per Ipopt iteration;
        /// default) or mumps (Ipopt's MUMPS, as in the paper's setup).
        #[arg(long, default_value = "structured")]
        kkt: String,
        /// Worker threads for the reduced solver (default: all cores; the output does not
        /// depend on it). The full-space solver runs in one thread.
        #[arg(long)]
        threads: Option<usize>,
        /// Continue the interrupted run in the output folder: only the missing points are
        /// solved (refused when the scenario, mesh or settings changed).
        #[arg(long)]
        resume: bool,
        /// Solve only shard I of N of the sweep (every N-th great circle), e.g. one task of a
        /// Slurm job array; combine the shards' folders with `softreach merge`.
        #[arg(long, value_name = "I/N", conflicts_with_all = ["resume", "jobs"])]
        shard: Option<String>,
        /// Run the sweep as N worker processes (shards, each owning whole great circles, so
        /// warm starts still chain), then merge and fill the gaps. The output is the same for
        /// any N. Meant for the full-space solver (Ipopt is not thread-safe).
        #[arg(long, value_name = "N", conflicts_with = "resume")]
        jobs: Option<usize>,
    },
    /// Merge the folders of a sharded boundary sweep (`boundary --shard I/N`) and fill the gaps.
    Merge {
        /// The shards' output folders (any order).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder.
        #[arg(short, long)]
        out: PathBuf,
        /// Worker threads for the reduced solver's gap filling (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Rebuild the surface and its numbers (volume, area, convex hull, folds) from a stored
    /// boundary.csv, and write boundary.vtp/.stl/.ply/.html/.png/.svg and surface.json.
    Surface {
        /// A boundary.csv of a full n_z x n_x sweep.
        csv: PathBuf,
        /// Output folder.
        #[arg(short, long)]
        out: PathBuf,
        /// Print a JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Can the tip reach this point? The closest reachable point, its distance and tensions.
    Reach {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Target point x,y,z in m.
        #[arg(
            long,
            value_delimiter = ',',
            allow_hyphen_values = true,
            required = true
        )]
        target: Vec<f64>,
        /// Reachable when the closest point is within this distance (m).
        #[arg(long, default_value_t = 1e-4)]
        tol: f64,
        /// Print a JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Compare two boundary CSV files (regression): exit 0 within tolerance, 1 outside, 2 bad input.
    Compare {
        /// Reference boundary.csv.
        a: PathBuf,
        /// Boundary to check.
        b: PathBuf,
        /// Tolerance on the symmetric Hausdorff distance (m).
        #[arg(long, default_value_t = 1e-4)]
        tol: f64,
        /// Print a JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Check a boundary ray by ray against a point cloud: no cloud point may be closer to a
    /// ray's target than the ray's boundary point. Exit 0 when none is, 1 when some are, 2 on
    /// bad input.
    Verify {
        /// boundary.csv (needs the vx,vy,vz and px,py,pz columns).
        boundary: PathBuf,
        /// The cloud: forward.csv, another boundary.csv, or any CSV with px,py,pz.
        cloud: PathBuf,
        /// A cloud point beats a ray when it is closer to the target by more than this (m).
        #[arg(long, default_value_t = 1e-6)]
        tol: f64,
        /// Print a JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Forward method: solve every tension vector of a grid (or random samples) and collect
    /// the tip positions (forward.csv, forward.vtp, summary.json).
    Forward {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output folder.
        #[arg(short, long)]
        out: PathBuf,
        /// Grid values per tendon, both bounds included (n_d^n_u points).
        #[arg(long, default_value_t = 100, conflicts_with = "samples")]
        nd: usize,
        /// Instead of the grid: this many uniform random tension vectors.
        #[arg(long)]
        samples: Option<usize>,
        /// Seed of the random tensions.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Worker threads (default: one per core); the output does not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Continue the interrupted run in the output folder (same options): the finished
        /// blocks are kept, the rest is solved.
        #[arg(long)]
        resume: bool,
    },
    /// Validate the boundary against the forward cloud: overlay figure, enclosure, distances,
    /// the paper's Tables I-II (report.md, report.json); or, with --combine, Fig. 11 from
    /// several report.json files.
    Report {
        /// Scenario file (TOML); not used with --combine.
        #[arg(required_unless_present = "combine")]
        scenario: Option<PathBuf>,
        /// Output folder (boundary/ and forward/ in it are reused when present).
        #[arg(short, long)]
        out: PathBuf,
        /// Use this boundary.csv instead of computing one.
        #[arg(long)]
        boundary: Option<PathBuf>,
        /// Use this forward.csv instead of computing one.
        #[arg(long)]
        forward: Option<PathBuf>,
        /// Grid values per tendon of the cloud (default: largest with n_d^n_u <= 10000).
        #[arg(long)]
        nd: Option<usize>,
        /// Override [rays] n_z for the boundary run.
        #[arg(long)]
        n_z: Option<usize>,
        /// Override [rays] n_x for the boundary run.
        #[arg(long)]
        n_x: Option<usize>,
        /// Points of the n_d = 100 grid timed for Table II when the cloud is not that grid
        /// (0: no timing).
        #[arg(long, default_value_t = 10_000)]
        timing_points: usize,
        /// Worker threads of the forward runs.
        #[arg(long)]
        threads: Option<usize>,
        /// Tolerance of the enclosure check (m).
        #[arg(long, default_value_t = 1e-6)]
        tol: f64,
        /// Ray solver of the boundary run: reduced (default, all cores) or full (one thread).
        #[arg(long, default_value = "reduced")]
        solver: String,
        /// KKT solver of the full-space ray solver: structured (default) or mumps.
        #[arg(long, default_value = "structured")]
        kkt: String,
        /// Fig. 11: combine these report.json files (one per scenario) instead.
        #[arg(long, num_args = 1.., conflicts_with_all = ["scenario", "boundary", "forward"])]
        combine: Vec<PathBuf>,
    },
    /// Describe the scenario's mesh: nodes, elements, free DOFs, volume, quality.
    Mesh {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Print a JSON object instead of text.
        #[arg(long)]
        json: bool,
        /// Write the mesh with element quality (ParaView .vtu).
        #[arg(long)]
        vtu: Option<PathBuf>,
    },
}

/// Set by the first Ctrl-C / SIGTERM: long runs finish the point in flight, save their
/// finished work and stop. A second signal exits at once.
static STOP: AtomicBool = AtomicBool::new(false);

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn"))
        .format_timestamp(None)
        .init();
    let _ = ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond interrupt: exiting now");
            std::process::exit(130);
        }
        eprintln!(
            "\ninterrupt: finishing the solves in flight and saving the finished work (press Ctrl-C again to exit at once)"
        );
    });
    let cli = Cli::parse();
    let mut out = String::new();
    let result = match cli.command {
        Command::Solve {
            scenario,
            u,
            json,
            vtu,
        } => cmd_solve(&mut out, &scenario, u, json, vtu.as_deref()),
        Command::Mesh {
            scenario,
            json,
            vtu,
        } => cmd_mesh(&mut out, &scenario, json, vtu.as_deref()),
        Command::Boundary {
            scenario,
            out: dir,
            n_z,
            n_x,
            solver,
            kkt,
            threads,
            resume,
            shard,
            jobs,
        } => {
            let solver = (solver.as_str(), kkt.as_str());
            match (shard, jobs) {
                (Some(sh), _) => cmd_shard(&mut out, &scenario, &dir, n_z, n_x, solver, &sh),
                (None, Some(j)) => {
                    cmd_jobs(&mut out, &scenario, &dir, n_z, n_x, solver, j, threads)
                }
                (None, None) => {
                    cmd_boundary(&mut out, &scenario, &dir, n_z, n_x, solver, threads, resume)
                }
            }
        }
        Command::Merge {
            dirs,
            out: dir,
            threads,
        } => cmd_merge(&mut out, &dirs, &dir, threads),
        Command::Reach {
            scenario,
            target,
            tol,
            json,
        } => cmd_reach(&mut out, &scenario, &target, tol, json),
        Command::Compare { a, b, tol, json } => cmd_compare(&mut out, &a, &b, tol, json),
        Command::Verify {
            boundary,
            cloud,
            tol,
            json,
        } => cmd_verify(&mut out, &boundary, &cloud, tol, json),
        Command::Surface {
            csv,
            out: dir,
            json,
        } => cmd_surface(&mut out, &csv, &dir, json),
        Command::Forward {
            scenario,
            out: dir,
            nd,
            samples,
            seed,
            threads,
            resume,
        } => cmd_forward(
            &mut out, &scenario, &dir, nd, samples, seed, threads, resume,
        ),
        Command::Report {
            scenario,
            out: dir,
            boundary,
            forward,
            nd,
            n_z,
            n_x,
            timing_points,
            threads,
            tol,
            solver,
            kkt,
            combine,
        } => match scenario {
            _ if !combine.is_empty() => cmd_fig11(&mut out, &dir, &combine),
            Some(sc) => (|| {
                let opts = softreach::forward::pipeline::ReportOptions {
                    boundary,
                    forward,
                    n_d: nd,
                    n_z,
                    n_x,
                    timing_points,
                    threads,
                    tol,
                    solver: solver.parse()?,
                    kkt: kkt.parse()?,
                };
                cmd_report(&mut out, &sc, &dir, &opts)
            })(),
            None => Err(Error::Usage(
                "report needs a scenario file (or --combine REPORT.json...)".into(),
            )),
        },
    };
    emit(&out);
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(exit_code(&e))
        }
    }
}

fn exit_code(e: &Error) -> u8 {
    match e {
        Error::Scenario { .. }
        | Error::MeshParse { .. }
        | Error::Mesh { .. }
        | Error::Usage(_)
        | Error::Io { .. } => 2,
        Error::NotConverged { .. } => 3,
        _ => 1,
    }
}

fn load(path: &Path) -> Result<(Scenario, Model, softreach::mesh::MeshReport), Error> {
    let sc = Scenario::load(path)?;
    let (model, report) = sc.build_model()?;
    Ok((sc, model, report))
}

fn cmd_solve(
    out: &mut String,
    path: &Path,
    u: Option<Vec<f64>>,
    json: bool,
    vtu: Option<&Path>,
) -> Result<ExitCode, Error> {
    let (sc, model, _) = load(path)?;
    let nu = model.n_tendons();
    let u = u.unwrap_or_else(|| vec![0.0; nu]);
    if u.len() != nu {
        return Err(Error::Usage(format!(
            "--u has {} values but the scenario has {nu} tendons ({})",
            u.len(),
            model
                .tendons
                .iter()
                .map(|t| t.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    for (k, (t, &uk)) in model.tendons.iter().zip(&u).enumerate() {
        if !(uk >= t.min_tension && uk <= t.max_tension) {
            return Err(Error::Usage(format!(
                "--u value {} for tendon {} ({}) is {uk} N, outside its bounds [{}, {}] N",
                k + 1,
                t.name,
                uk,
                t.min_tension,
                t.max_tension
            )));
        }
    }
    let mut solver = StaticSolver::new(&model, sc.newton_settings())?;
    let t0 = Instant::now();
    let res = solver.solve(&model, &u, Start::Rest);
    let wall = t0.elapsed().as_secs_f64();
    let eq = match res {
        Ok(eq) => eq,
        Err(Error::NotConverged {
            message,
            iterations,
            residual,
        }) => {
            if json {
                let js = json!({
                    "u": u, "converged": false, "iterations": iterations, "residual": residual,
                    "wall_seconds": wall, "message": message,
                });
                wln!(out, "{}", serde_json::to_string_pretty(&js).expect("json"));
            }
            return Err(Error::NotConverged {
                message,
                iterations,
                residual,
            });
        }
        Err(e) => return Err(e),
    };
    let p = model.effector_position(&eq.q);
    let d = p - model.effector_rest();
    let lengths = model.tendon_lengths(&eq.q, &mut Default::default());
    if let Some(path) = vtu {
        write_solution_vtu(path, &model, &eq.q)?;
    }
    if json {
        let js = json!({
            "scenario": path,
            "u": u,
            "effector": [p.x, p.y, p.z],
            "displacement": [d.x, d.y, d.z],
            "converged": eq.converged,
            "iterations": eq.iterations,
            "load_steps": eq.load_steps,
            "factorizations": eq.factorizations,
            "residual": eq.residual,
            "wall_seconds": wall,
            "free_dofs": model.n_free,
            "tendon_lengths": lengths,
        });
        wln!(out, "{}", serde_json::to_string_pretty(&js).expect("json"));
    } else {
        wln!(out, "scenario     {}", path.display());
        wln!(out, "free dofs    {}", model.n_free);
        wln!(out, "tensions     {:?} N", u);
        wln!(
            out,
            "effector     ({:.6e}, {:.6e}, {:.6e}) m",
            p.x,
            p.y,
            p.z
        );
        wln!(
            out,
            "displacement ({:.6e}, {:.6e}, {:.6e}) m  |d| = {:.6e} m",
            d.x,
            d.y,
            d.z,
            d.norm()
        );
        wln!(
            out,
            "converged    {} in {} Newton iterations, {} load step(s), residual {:.2e}",
            eq.converged,
            eq.iterations,
            eq.load_steps,
            eq.residual
        );
        wln!(out, "wall time    {:.3} s", wall);
        if let Some(path) = vtu {
            wln!(out, "wrote        {}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Deformed mesh with displacement (m) and von Mises Cauchy stress (Pa) per element.
fn write_solution_vtu(path: &Path, model: &Model, q: &[f64]) -> Result<(), Error> {
    let x = model.positions(q);
    let disp = model.displacements(q);
    let vm = softreach::fem::model::von_mises_per_element(model, q);
    write_vtu(
        path,
        &x,
        &model.mesh,
        &[PointField::Vector("displacement", &disp)],
        &[CellField::Scalar("von_mises", &vm)],
    )
}

fn cmd_mesh(
    out: &mut String,
    path: &Path,
    json: bool,
    vtu: Option<&Path>,
) -> Result<ExitCode, Error> {
    let (_, model, report) = load(path)?;
    let mesh = &model.mesh;
    let q = quality_stats(mesh);
    let (lo, hi) = mesh.bounding_box();
    let fixed_nodes = mesh.n_nodes() - model.n_free / 3;
    // Through the elements' quadrature: a quadratic element's volume includes its curved faces.
    let volume: f64 = model.elements.iter().map(|el| el.volume()).sum();
    let order = mesh.order();
    let elements = match order {
        Order::Linear => "linear (4-node tetrahedra)",
        Order::Quadratic => "quadratic (10-node tetrahedra)",
    };
    if let Some(p) = vtu {
        let rr: Vec<f64> = mesh
            .tets
            .iter()
            .map(|t| radius_ratio(&mesh.nodes, t))
            .collect();
        let fixed: Vec<f64> = (0..mesh.n_nodes())
            .map(|n| {
                if model.dof_map[3 * n] == softreach::fem::assembly::NONE {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        write_vtu(
            p,
            &mesh.nodes,
            mesh,
            &[PointField::Scalar("fixed", &fixed)],
            &[CellField::Scalar("radius_ratio", &rr)],
        )?;
    }
    let pe = model.effector_rest();
    if json {
        let js = json!({
            "scenario": path,
            "nodes": mesh.n_nodes(),
            "tets": mesh.n_tets(),
            "order": order.degree(),
            "fixed_nodes": fixed_nodes,
            "free_dofs": model.n_free,
            "volume": volume,
            "bounding_box": [[lo.x, lo.y, lo.z], [hi.x, hi.y, hi.z]],
            "quality": q,
            "reoriented": report.reoriented.len(),
            "dropped_nodes": report.dropped_nodes,
            "skipped_cells": report.skipped_cells,
            "tendons": model.n_tendons(),
            "effector": [pe.x, pe.y, pe.z],
            "stiffness_nnz": model.pattern.nnz(),
        });
        wln!(out, "{}", serde_json::to_string_pretty(&js).expect("json"));
    } else {
        wln!(out, "scenario      {}", path.display());
        wln!(
            out,
            "nodes         {} ({} fixed)",
            mesh.n_nodes(),
            fixed_nodes
        );
        wln!(out, "tetrahedra    {}", mesh.n_tets());
        wln!(out, "elements      {elements}");
        wln!(out, "free dofs     {}", model.n_free);
        wln!(out, "volume        {:.6e} m^3", volume);
        wln!(
            out,
            "bounding box  ({:.4}, {:.4}, {:.4}) .. ({:.4}, {:.4}, {:.4}) m",
            lo.x,
            lo.y,
            lo.z,
            hi.x,
            hi.y,
            hi.z
        );
        wln!(
            out,
            "quality       radius ratio min {:.3} (element {}), mean {:.3}",
            q.min,
            q.worst_element,
            q.mean
        );
        wln!(
            out,
            "edges         {:.3e} .. {:.3e} m",
            q.min_edge,
            q.max_edge
        );
        wln!(out, "tendons       {}", model.n_tendons());
        wln!(
            out,
            "effector      ({:.6}, {:.6}, {:.6}) m",
            pe.x,
            pe.y,
            pe.z
        );
        if !report.reoriented.is_empty() || report.dropped_nodes > 0 || report.skipped_cells > 0 {
            wln!(
                out,
                "import        {} elements reoriented, {} unused nodes dropped, {} non-tetrahedral cells skipped",
                report.reoriented.len(),
                report.dropped_nodes,
                report.skipped_cells
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

#[allow(clippy::too_many_arguments)]
fn cmd_boundary(
    out: &mut String,
    path: &Path,
    dir: &Path,
    n_z: Option<usize>,
    n_x: Option<usize>,
    (solver, kkt): (&str, &str),
    threads: Option<usize>,
    resume: bool,
) -> Result<ExitCode, Error> {
    use softreach::io::progress::Progress;
    use softreach::workspace::job::BoundaryJob;
    use softreach::workspace::run::{RunOptions, SolverKind};
    let kind: SolverKind = solver.parse()?;
    let threads = match (kind, threads) {
        (_, Some(0)) => return Err(Error::Usage("--threads must be at least 1".into())),
        (SolverKind::Full, Some(n)) if n > 1 => {
            return Err(Error::Usage(
                "--threads applies to the reduced solver only: Debian's Ipopt is not thread-safe"
                    .into(),
            ));
        }
        (SolverKind::Full, _) => 1,
        (SolverKind::Reduced, Some(n)) => n,
        (SolverKind::Reduced, None) => softreach::cores(),
    };
    let options = RunOptions {
        solver: kind,
        threads,
        kkt: kkt.parse()?,
    };
    let t0 = Instant::now();
    let sc = boundary_scenario(path, n_z, n_x)?;
    let (model, _) = sc.build_model()?;
    let mut progress = Progress::new("boundary");
    let outcome = BoundaryJob::new(&sc, &model, options)
        .out_dir(dir)
        .resume(resume)
        .resume_command(format!(
            "softreach boundary {} -o {} --resume",
            path.display(),
            dir.display()
        ))
        .run(&STOP, |p| progress.update(p.done, p.planned, p.failed))?;
    progress.finish();
    let run = &outcome.run;
    let interrupted = outcome.interrupted();
    let surface = outcome.surface_stats().cloned();
    let s = &run.summary;
    wln!(out, "scenario      {}", path.display());
    wln!(out, "free dofs     {}", model.n_free);
    wln!(
        out,
        "solves        {} rays + {} gap points ({} gaps, r = {:.3e} m)",
        s.operations.rays,
        s.operations.gap_solves,
        s.counters.gaps,
        s.gap_threshold.unwrap_or(f64::NAN)
    );
    wln!(
        out,
        "labels        {} boundary, {} interior, {} failed",
        s.counters.boundary,
        s.counters.interior,
        s.counters.failed
    );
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
    wln!(
        out,
        "wall time     {:.2} s ({:.3} s per solve)",
        t0.elapsed().as_secs_f64(),
        s.seconds_per_solve
    );
    let certified = print_certificate(out, s);
    print_surface(out, dir, surface.as_ref());
    if interrupted {
        eprintln!(
            "interrupted: {} of {} planned solves done and saved in {}; continue with\n  softreach boundary {} -o {} --resume",
            run.points.len(),
            outcome.planned(),
            dir.display(),
            path.display(),
            dir.display()
        );
        return Ok(ExitCode::from(130));
    }
    if s.counters.failed > 0 || !certified {
        return Ok(ExitCode::from(4));
    }
    Ok(ExitCode::SUCCESS)
}

/// Print the seeding, the neighbour passes and the optimality certificate of a boundary run;
/// warn (naming the rays) when a point is beaten. Returns whether the certificate holds.
fn print_certificate(out: &mut String, s: &softreach::workspace::run::BoundarySummary) -> bool {
    let c = &s.counters;
    wln!(
        out,
        "seeds         {} equilibria ({}^{} grid) in {:.2} s; {} re-solves from seeds ({} won, {:.2} s)",
        s.seeding.seeds,
        s.seeding.n_d,
        s.mesh.tendons,
        s.seeding.seconds,
        c.seed_resolves,
        c.seed_wins,
        c.seed_resolve_seconds
    );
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
fn boundary_scenario(
    path: &Path,
    n_z: Option<usize>,
    n_x: Option<usize>,
) -> Result<Scenario, Error> {
    let mut sc = Scenario::load(path)?;
    softreach::workspace::job::set_ray_counts(&mut sc, n_z, n_x)
        .map_err(|e| Error::Usage(format!("--n-z / --n-x: {e}")))?;
    Ok(sc)
}

fn cmd_shard(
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
    write_csv(&dir.join("boundary.csv"), &run.points, model.n_tendons())?;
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
fn cmd_jobs(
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

fn cmd_merge(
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
            .map_err(|e| Error::Usage(format!("{}: {e}", f.display())))?;
        if v["complete"].as_bool() != Some(true) {
            return Err(Error::Usage(format!(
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
        return Err(Error::Usage(format!(
            "{} or its mesh changed since the shards were solved; solve them again",
            path.display()
        )));
    }
    let shards: Vec<_> = metas
        .iter()
        .map(|(d, _)| read_points(&d.join("boundary.csv"), model.n_tendons()))
        .collect::<Result<_, _>>()?;
    let mut progress = softreach::io::progress::Progress::new("merge (gaps)");
    let run = merge_shards(&sc, &model, settings, options, &shards, &STOP, |d, p, _| {
        progress.update(d, p, 0)
    })?;
    progress.finish();
    let surface = write_boundary_outputs(dir, &run, model.n_tendons())?;
    let s = &run.summary;
    wln!(out, "merged        {n} shards of {}", path.display());
    wln!(
        out,
        "solves        {} rays + {} gap points ({} gaps); {} boundary, {} interior, {} failed",
        s.operations.rays,
        s.operations.gap_solves,
        s.counters.gaps,
        s.counters.boundary,
        s.counters.interior,
        s.counters.failed
    );
    wln!(
        out,
        "wall time     {:.2} s (merge and gaps)",
        t0.elapsed().as_secs_f64()
    );
    let certified = print_certificate(out, s);
    print_surface(out, dir, surface.as_ref());
    if s.interrupted {
        eprintln!("interrupted while filling gaps; run merge again");
        return Ok(ExitCode::from(130));
    }
    if s.counters.failed > 0 || !certified {
        return Ok(ExitCode::from(4));
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_reach(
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
    let a = softreach::workspace::run::reach(&model, v, tol, sc.newton_settings())?;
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
        wln!(out, "tensions      {:?} N", a.u);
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

fn cmd_compare(
    out: &mut String,
    a: &Path,
    b: &Path,
    tol: f64,
    json: bool,
) -> Result<ExitCode, Error> {
    use softreach::workspace::boundary::{compare, read_csv};
    if !(tol >= 0.0 && tol.is_finite()) {
        return Err(Error::Usage("--tol must be a length >= 0 in m".into()));
    }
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

fn cmd_verify(
    out: &mut String,
    boundary: &Path,
    cloud: &Path,
    tol: f64,
    json: bool,
) -> Result<ExitCode, Error> {
    if !(tol >= 0.0 && tol.is_finite()) {
        return Err(Error::Usage("--tol must be a length >= 0 in m".into()));
    }
    let c = softreach::workspace::certificate::verify_files(boundary, cloud, tol)?;
    if json {
        let js = json!({ "boundary": boundary, "cloud": cloud, "passed": c.passes(), "check": c });
        wln!(out, "{}", serde_json::to_string_pretty(&js).expect("json"));
    } else {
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

/// The surface's numbers and where the files are.
fn print_surface(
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
    // Without a surface there is no .stl or .ply.
    let files: Vec<&str> = SURFACE_FILES
        .iter()
        .copied()
        .filter(|f| surface.is_some() || !(f.ends_with(".stl") || f.ends_with(".ply")))
        .collect();
    wln!(
        out,
        "wrote         {}/{{boundary.csv, summary.json, {}}}",
        dir.display(),
        files.join(", ")
    );
}

fn cmd_surface(out: &mut String, csv: &Path, dir: &Path, json: bool) -> Result<ExitCode, Error> {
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

#[allow(clippy::too_many_arguments)]
fn cmd_forward(
    out: &mut String,
    path: &Path,
    dir: &Path,
    nd: usize,
    samples: Option<usize>,
    seed: u64,
    threads: Option<usize>,
    resume: bool,
) -> Result<ExitCode, Error> {
    use softreach::forward::{
        ForwardSettings, TensionSet, read_forward_csv, resume_forward, write_forward_outputs,
    };
    let (sc, model, _) = load(path)?;
    let tensions = match samples {
        Some(count) => TensionSet::Samples { count, seed },
        None => TensionSet::Grid { n_d: nd },
    };
    let mut settings = ForwardSettings::new(tensions, sc.newton_settings());
    settings.threads = threads;
    // Everything but the thread count determines the rows.
    let key = format!(
        "{:?} {:?} {}",
        settings.tensions, settings.newton, settings.block_len
    );
    let fingerprint = softreach::workspace::run::inputs_fingerprint(&sc, &[key.as_bytes()])?;
    let state_file = dir.join("resume.json");
    let previous = if resume {
        softreach::workspace::job::ResumeState::check(&state_file, &fingerprint)?;
        read_forward_csv(&dir.join("forward.csv"))?
    } else {
        Vec::new()
    };
    let progress = std::sync::Mutex::new(softreach::io::progress::Progress::new("forward"));
    let run = resume_forward(
        Some(&sc),
        &model,
        &settings,
        &previous,
        &STOP,
        &|done, total| {
            if let Ok(mut p) = progress.lock() {
                p.update(done, total, 0);
            }
        },
    )?;
    if let Ok(mut p) = progress.lock() {
        p.finish();
    }
    write_forward_outputs(dir, &run)?;
    let s = &run.summary;
    softreach::workspace::job::ResumeState {
        fingerprint,
        rows: s.points,
        complete: !s.interrupted,
        resume: format!(
            "softreach forward {} -o {} --resume (with the same options)",
            path.display(),
            dir.display()
        ),
    }
    .write(&state_file)?;
    wln!(out, "scenario      {}", path.display());
    wln!(out, "free dofs     {}", model.n_free);
    wln!(
        out,
        "points        {} ({} converged, {} failed)",
        s.points,
        s.converged,
        s.failures
    );
    wln!(
        out,
        "work          {} linear solves ({:.2} per point), {} factorizations, solved by {:?}",
        s.counters.iterations,
        s.mean_iterations,
        s.factorizations,
        s.solved_by
    );
    wln!(
        out,
        "wall time     {:.2} s ({:.2} ms per point) on {} threads",
        s.wall_seconds,
        1e3 * s.seconds_per_point,
        s.threads
    );
    wln!(
        out,
        "wrote         {}/{{forward.csv, forward.vtp, summary.json}}",
        dir.display()
    );
    if s.interrupted {
        eprintln!(
            "interrupted: {} of {} points done (whole blocks) and saved in {}; continue with the same command plus --resume",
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

fn cmd_report(
    out: &mut String,
    path: &Path,
    dir: &Path,
    opts: &softreach::forward::pipeline::ReportOptions,
) -> Result<ExitCode, Error> {
    let sc = Scenario::load(path)?;
    let run = softreach::forward::pipeline::run_report(&sc, dir, opts)?;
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
    let secs = |m: &softreach::forward::report::MethodCost| match m.seconds {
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

fn cmd_fig11(out: &mut String, dir: &Path, reports: &[PathBuf]) -> Result<ExitCode, Error> {
    let rows = softreach::forward::report::write_fig11(dir, reports)?;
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
