//! `softreach` command line: parse arguments, set up logging and the Ctrl-C flag, dispatch to
//! the commands in `cli/` (which call the library and print), map errors to exit codes (0
//! success, 1 failure of a computation, 2 bad input, 3 no equilibrium found).

use clap::{Parser, Subcommand};
use softreach::error::Error;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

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

mod cli;
use cli::boundary::{cmd_boundary, cmd_jobs, cmd_merge, cmd_shard, cmd_surface};
use cli::checks::{cmd_compare, cmd_reach, cmd_verify};
use cli::converge::cmd_converge;
use cli::forward::{cmd_fig11, cmd_forward, cmd_report};
use cli::inspect::{cmd_mesh, cmd_solve};

/// What `softreach --version` prints after the name: this package's version, the model
/// revision ([`softreach::MODEL_REVISION`], which `--resume` checks) and the Ipopt version it
/// was built against (from `pkg-config --modversion ipopt` in build.rs; Ipopt 3.11 has no
/// run-time version call, see vendor-notes.md), e.g. `0.9.0, model revision 2 (Ipopt 3.11.9)`.
static VERSION: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
    format!(
        "{} (Ipopt {})",
        softreach::version_key(),
        env!("SOFTREACH_IPOPT_VERSION")
    )
});

#[derive(Parser)]
#[command(
    name = "softreach",
    version = VERSION.as_str(),
    about = "Reachable workspace of soft robots driven by cables and pressurized cavities (static FEM)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve the static equilibrium at given actuator inputs.
    Solve {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Inputs, comma separated, one per actuator: tensions (N), then pressures (Pa) (default: all zero).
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
        /// Ray solver: reduced (equilibrium eliminated, projected Newton in the inputs;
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
        /// Solve every ray, even those whose solution is the mirror image of an earlier
        /// ray's (sets [rays] mirror = false; shards always solve every ray).
        #[arg(long)]
        no_mirror: bool,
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
    /// Can the tip reach this point? The closest reachable point, its distance and inputs.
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
    /// Check a boundary ray by ray against point clouds: no cloud point may be closer to a
    /// ray's target than the ray's boundary point. Exit 0 when none is, 1 when some are, 2 on
    /// bad input.
    Verify {
        /// boundary.csv (needs the vx,vy,vz and px,py,pz columns).
        boundary: PathBuf,
        /// The clouds, checked as one: forward.csv files, other boundary.csv files, or any CSV
        /// with px,py,pz (for instance the clouds of a sub-workspace: the same robot with some
        /// actuators held at zero).
        #[arg(required = true, num_args = 1..)]
        clouds: Vec<PathBuf>,
        /// A cloud point beats a ray when it is closer to the target by more than this (m).
        #[arg(long, default_value_t = 1e-6)]
        tol: f64,
        /// Print a JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Forward method: solve every input vector of a grid (or random samples) and collect
    /// the tip positions (forward.csv, forward.vtp, summary.json).
    Forward {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output folder.
        #[arg(short, long)]
        out: PathBuf,
        /// Grid values per actuator, both bounds included (n_d^n_u points).
        #[arg(long, default_value_t = 100, conflicts_with = "samples")]
        nd: usize,
        /// Instead of the grid: this many input vectors, drawn by --sequence.
        #[arg(long)]
        samples: Option<usize>,
        /// How the --samples vectors are drawn: random (uniform, the default), sobol
        /// (Owen-scrambled Sobol, at most 2^16 points) or halton (scrambled Halton).
        #[arg(long, value_parser = ["random", "sobol", "halton"])]
        sequence: Option<String>,
        /// Seed of the random inputs, or of the Sobol or Halton scrambling.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Worker threads (default: one per core); the output does not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// On a model with a coarser level, solve a point from rest through that level when
        /// its step from the previous point of the walk is more than this fraction of some
        /// input's range (0: every point; 1: none). 0 can pay for scattered samples on a
        /// large mesh.
        #[arg(long, default_value_t = softreach::forward::chord::FAR_STEP)]
        far_step: f64,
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
        /// Grid values per actuator of the cloud (default: largest with n_d^n_u <= 10000).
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
    /// Mesh convergence: solve at a few inputs on the scenario's mesh and on it refined
    /// uniformly once, twice, ... ([mesh] refine + 1, + 2; each halves the element size), and
    /// estimate the mesh's error in the tip displacement (Richardson). Exit 0 when the
    /// scenario's mesh is shown within --tol at every input, 1 otherwise, 2 on bad input.
    Converge {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// An input vector, comma separated, one value per actuator (tensions in N, then
        /// pressures in Pa); repeat for more. Default: each actuator at its upper bound alone.
        #[arg(long, allow_hyphen_values = true)]
        u: Vec<String>,
        /// Meshes in the study: the scenario's and levels - 1 refinements (2 gives a lower
        /// bound on the error, 3 an estimate; each level has about 8 times the elements).
        #[arg(long, default_value_t = 3)]
        levels: usize,
        /// Relative tolerance of the verdict on the tip displacement.
        #[arg(long, default_value_t = softreach::convergence::TOLERANCE)]
        tol: f64,
        /// Print a JSON object instead of text.
        #[arg(long)]
        json: bool,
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

/// Set by the first Ctrl-C / SIGTERM: long runs abandon the solves in flight (their Newton and
/// Ipopt iterations watch it, see `softreach::stop`), save their finished work and stop. A
/// second signal exits at once.
pub(crate) static STOP: AtomicBool = AtomicBool::new(false);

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
            "\ninterrupt: stopping and saving the finished work (press Ctrl-C again to exit at once)"
        );
    });
    let cli = Cli::parse();
    let mut out = String::new();
    // Every solve below watches the interrupt flag (see `softreach::stop`).
    let result = softreach::stop::watching(&STOP, || match cli.command {
        Command::Solve {
            scenario,
            u,
            json,
            vtu,
        } => cmd_solve(&mut out, &scenario, u, json, vtu.as_deref()),
        Command::Converge {
            scenario,
            u,
            levels,
            tol,
            json,
        } => cmd_converge(&mut out, &scenario, &u, levels, tol, json),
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
            no_mirror,
        } => {
            let solver = (solver.as_str(), kkt.as_str());
            match (shard, jobs) {
                (Some(sh), _) => cmd_shard(&mut out, &scenario, &dir, n_z, n_x, solver, &sh),
                (None, Some(j)) => {
                    cmd_jobs(&mut out, &scenario, &dir, n_z, n_x, solver, j, threads)
                }
                (None, None) => {
                    let opts = (threads, resume, !no_mirror);
                    cmd_boundary(&mut out, &scenario, &dir, n_z, n_x, solver, opts)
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
            clouds,
            tol,
            json,
        } => cmd_verify(&mut out, &boundary, &clouds, tol, json),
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
            sequence,
            seed,
            threads,
            far_step,
            resume,
        } => (|| {
            let sequence = match (&sequence, samples) {
                (Some(_), None) => {
                    return Err(Error::Usage(
                        "--sequence chooses how the --samples input vectors are drawn: give --samples N with it (the --nd grid has no sequence)".into(),
                    ));
                }
                (Some(s), Some(_)) => s.parse()?,
                (None, _) => softreach::forward::sequence::Sequence::Random,
            };
            cmd_forward(
                &mut out,
                &scenario,
                &dir,
                (nd, samples, sequence, seed),
                threads,
                far_step,
                resume,
            )
        })(),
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
                let opts = softreach::report::pipeline::ReportOptions {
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
    });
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
        | Error::InvalidArgument(_)
        | Error::Io { .. } => 2,
        Error::NotConverged { .. } => 3,
        Error::Interrupted => 130,
        // A bug (Error::Internal) or a failed computation.
        _ => 1,
    }
}
