//! The forward method (the paper's Section IV-A): discretize the tension box `U`, solve the
//! equilibrium `r(q; u) = 0` at every tension vector and collect the tip positions
//! `p_E(q(u))`, a point cloud that fills the reachable workspace.
//!
//! - Tensions ([`TensionSet`]): a grid of `n_d` evenly spaced values per tendon over
//!   `[min_tension, max_tension]`, both bounds included (`n_d^n_u` points; the paper's
//!   `n_d = 100` on `[0, 100]` N is a step of 100/99 ≈ 1.01 N), or `M` input vectors from a
//!   seed: uniform random ones, or the first `M` points of a scrambled Sobol or Halton
//!   sequence ([`sequence`]) mapped affinely onto the box.
//! - Continuation: the grid is walked in serpentine (boustrophedon) order, so consecutive
//!   points differ by one step of one tendon. Each point starts from a predictor extrapolated
//!   from the walk's last equilibria (quadratic along a straight stretch of the walk) and is
//!   solved by chord iterations ([`chord`]), falling back to full Newton and then to load
//!   stepping from rest. A point without equilibrium is recorded as failed, never dropped.
//! - Parallelism: the walk is cut into blocks of [`ForwardSettings::block_len`] points, a
//!   length fixed independently of the number of threads; each block starts from rest with its
//!   own solver and blocks run on a rayon pool. Every number written depends only on the block's
//!   own walk, so the output files are identical whatever the thread count.
//! - Interruption: a stopped run keeps every point finished before the stop;
//!   [`resume_forward`] solves the rest, and
//!   [`ForwardJob`](crate::workspace::forward_job::ForwardJob) keeps a run's finished
//!   points on disk as it goes, so that even a killed run resumes.
//!
//! Rows are written in grid order: index `Σ_k i_k n_d^{n_u−1−k}` (tendon 1 slowest), or the
//! sample index.

pub mod chord;
pub mod sequence;

use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use crate::io::vtu::{PointField, write_vtp_points};
use crate::scenario::Scenario;
use crate::statics::Model;
use crate::statics::NewtonSettings;
use crate::statics::model::{MeshSize, mesh_size};
use chord::{ChordSettings, ChordSolver, SolveCounters, SolveKind};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

/// Largest number of tension vectors one run accepts.
pub const MAX_POINTS: usize = 20_000_000;

/// Which tension vectors to solve.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "mode", rename_all = "lowercase")]
pub enum TensionSet {
    /// `n_d` evenly spaced values per tendon over its bounds, both included: `n_d^n_u` points.
    Grid {
        /// Values per tendon (≥ 2).
        n_d: usize,
    },
    /// `count` tension vectors drawn uniformly from the box of bounds (splitmix64 from `seed`).
    Samples {
        /// Number of samples (≥ 1).
        count: usize,
        /// Seed of the generator.
        seed: u64,
    },
    /// The first `count` points of the Owen-scrambled Sobol sequence of `seed`
    /// ([`sequence::sobol_point`]) mapped affinely onto the box of bounds: `lo + (hi − lo) s`.
    Sobol {
        /// Number of points (1 to 2^16).
        count: usize,
        /// Seed of the scramble: two seeds give independent sequences.
        seed: u64,
    },
    /// The first `count` points of the Halton sequence with random digit permutations drawn
    /// from `seed` ([`sequence::Halton`]), mapped onto the box of bounds likewise.
    Halton {
        /// Number of points (≥ 1).
        count: usize,
        /// Seed of the digit permutations.
        seed: u64,
    },
    /// Given input vectors, row-major `(count, n_u)`, each inside the box of bounds (the
    /// sweep's Sobol seeds, [`crate::workspace::seeds`]). Indexed in the given order.
    Points {
        /// The inputs.
        u: Vec<f64>,
    },
}

impl TensionSet {
    /// `count` vectors of `sequence` from `seed`: [`TensionSet::Samples`] for
    /// [`Sequence::Random`](sequence::Sequence::Random), else the Sobol or Halton set.
    pub fn samples(sequence: sequence::Sequence, count: usize, seed: u64) -> Self {
        use sequence::Sequence;
        match sequence {
            Sequence::Random => TensionSet::Samples { count, seed },
            Sequence::Sobol => TensionSet::Sobol { count, seed },
            Sequence::Halton => TensionSet::Halton { count, seed },
        }
    }

    /// How the set was drawn, for `summary.json`'s `sampling`.
    pub fn sampling(&self) -> Sampling {
        let none = Sampling {
            kind: "",
            nd: None,
            samples: None,
            seed: None,
            scrambling: None,
        };
        match *self {
            TensionSet::Grid { n_d } => Sampling {
                kind: "grid",
                nd: Some(n_d),
                ..none
            },
            TensionSet::Samples { count, seed } => Sampling {
                kind: "random",
                samples: Some(count),
                seed: Some(seed),
                ..none
            },
            TensionSet::Sobol { count, seed } => Sampling {
                kind: "sobol",
                samples: Some(count),
                seed: Some(seed),
                scrambling: Some("owen"),
                ..none
            },
            TensionSet::Halton { count, seed } => Sampling {
                kind: "halton",
                samples: Some(count),
                seed: Some(seed),
                scrambling: Some("random digit permutations"),
                ..none
            },
            TensionSet::Points { ref u } => Sampling {
                kind: "points",
                samples: Some(u.len()),
                ..none
            },
        }
    }
}

/// How the input vectors of a forward run were chosen (`summary.json`'s `sampling`): `{"kind":
/// "grid", "nd": N}`, or `{"kind": "random" | "sobol" | "halton", "samples": N, "seed": S}`
/// (with `"scrambling"` for the quasi-random sequences).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sampling {
    /// `grid`, `random`, `sobol`, `halton` or `points`.
    pub kind: &'static str,
    /// Grid values per actuator (grids only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nd: Option<usize>,
    /// Input vectors (all but grids; for `points`, the number of coordinates given).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
    /// The seed (random, Sobol and Halton).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The sequence's scrambling: `owen` (Sobol) or `random digit permutations` (Halton).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scrambling: Option<&'static str>,
}

/// The longest block of the walk that [`ForwardSettings::block_len_for`] chooses.
pub const MAX_BLOCK: usize = 500;

/// The number of blocks that [`ForwardSettings::block_len_for`] cuts a walk of up to
/// `MIN_BLOCKS × MAX_BLOCK` points into (longer walks get blocks of [`MAX_BLOCK`] points), so
/// that a run of a few hundred points spreads over the cores (a walk of 256 points in one
/// block of 500 ran on one core of two). Each block starts from rest, which costs a few chord
/// points' worth of work per block.
pub const MIN_BLOCKS: usize = 8;

/// Settings of a forward run (documented defaults in [`ForwardSettings::new`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForwardSettings {
    /// The tension vectors.
    pub tensions: TensionSet,
    /// Points per block of the walk (each block starts from rest). Fixed independently of the
    /// thread count so that the output does not depend on it. Default 0: chosen from the
    /// walk's length ([`ForwardSettings::block_len_for`]): [`MIN_BLOCKS`] blocks, of at most
    /// [`MAX_BLOCK`] points.
    pub block_len: usize,
    /// Worker threads; None = one per core. Does not change the output.
    #[serde(skip)]
    pub threads: Option<usize>,
    /// Solve only `limit` points of the walk: its first ones (a contiguous subgrid at the full
    /// resolution, used to time grids too large to run). None = all.
    pub limit: Option<usize>,
    /// With `limit` on a grid: the `limit` points as this many stretches of the walk, of equal
    /// length (to one point), starting at evenly spaced positions along it, each its own block
    /// from rest (a timing sample of the whole walk rather than of its first corner, where
    /// the first inputs stay at their lower bounds). Default 1: the walk's first `limit`
    /// points.
    pub stretches: usize,
    /// Order of the predictor's extrapolation along the walk: 0 (previous equilibrium),
    /// 1 (linear) or 2 (quadratic). Default 2.
    pub predictor_order: usize,
    /// Chord iteration settings.
    pub chord: ChordSettings,
    /// Newton settings: the convergence tolerance and the fallback solver.
    #[serde(serialize_with = "serialize_newton")]
    pub newton: NewtonSettings,
    /// Keep every converged point's equilibrium q in [`ForwardRun::states`] (for warm starts
    /// of the ray solvers from the cloud; costs n_free floats per point). Default false.
    #[serde(skip)]
    pub keep_states: bool,
    /// Check every equilibrium for self-contact and mark those in which the body passes
    /// through itself [`ForwardPoint::excluded`] (`[solver] self_contact = "exclude"`). Default
    /// false: no check (it costs about as much as a chord solve on a small mesh).
    pub exclude_self_contact: bool,
}

fn serialize_newton<S: serde::Serializer>(
    n: &NewtonSettings,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    use serde::ser::SerializeStruct;
    let mut st = s.serialize_struct("NewtonSettings", 5)?;
    st.serialize_field("rtol", &n.rtol)?;
    st.serialize_field("max_iterations", &n.max_iterations)?;
    st.serialize_field("min_load_step", &n.min_load_step)?;
    st.serialize_field("max_load_steps", &n.max_load_steps)?;
    st.serialize_field("min_line_step", &n.min_line_step)?;
    st.end()
}

impl ForwardSettings {
    /// Defaults for `tensions` with `scenario`'s Newton settings and its `[solver]
    /// self_contact` choice.
    pub fn for_scenario(tensions: TensionSet, scenario: &Scenario) -> Self {
        let mut s = ForwardSettings::new(tensions, scenario.newton_settings());
        s.exclude_self_contact =
            scenario.self_contact_mode() == crate::scenario::SelfContactMode::Exclude;
        s
    }

    /// Defaults for `tensions` with the scenario's Newton settings.
    pub fn new(tensions: TensionSet, newton: NewtonSettings) -> Self {
        ForwardSettings {
            tensions,
            block_len: 0,
            threads: None,
            limit: None,
            stretches: 1,
            predictor_order: 2,
            chord: ChordSettings::default(),
            newton,
            keep_states: false,
            exclude_self_contact: false,
        }
    }

    /// The block length for a walk of `points` points: [`ForwardSettings::block_len`] when
    /// it is set (> 0); else `⌈points / MIN_BLOCKS⌉`, at most [`MAX_BLOCK`] (and at least 1).
    /// It depends on the walk only, never on the thread count.
    pub fn block_len_for(&self, points: usize) -> usize {
        if self.block_len > 0 {
            self.block_len
        } else {
            points.div_ceil(MIN_BLOCKS).clamp(1, MAX_BLOCK)
        }
    }

    /// Check the settings.
    pub fn validate(&self) -> Result<()> {
        match self.tensions {
            TensionSet::Grid { n_d } if n_d < 2 => {
                return Err(Error::InvalidArgument(format!(
                    "--nd must be at least 2 (both tension bounds are grid values), got {n_d}"
                )));
            }
            TensionSet::Samples { count: 0, .. }
            | TensionSet::Sobol { count: 0, .. }
            | TensionSet::Halton { count: 0, .. } => {
                return Err(Error::InvalidArgument(
                    "--samples must be at least 1".into(),
                ));
            }
            TensionSet::Sobol { count, .. } if count > sequence::SOBOL_MAX_POINTS => {
                return Err(Error::InvalidArgument(format!(
                    "--sequence sobol takes at most --samples {} (2^16, the length of the Sobol sequence used), got {count}; use --sequence halton for more",
                    sequence::SOBOL_MAX_POINTS
                )));
            }
            TensionSet::Points { ref u } if u.is_empty() => {
                return Err(Error::InvalidArgument("no input vectors to solve".into()));
            }
            _ => {}
        }
        if self.threads == Some(0) {
            return Err(Error::InvalidArgument(
                "--threads must be at least 1".into(),
            ));
        }
        if self.stretches == 0 {
            return Err(Error::InvalidArgument(
                "the number of stretches of the walk must be at least 1".into(),
            ));
        }
        if self.stretches > 1
            && !(self.limit.is_some() && matches!(self.tensions, TensionSet::Grid { .. }))
        {
            return Err(Error::InvalidArgument(
                "stretches of the walk need a grid and a point limit".into(),
            ));
        }
        if self.limit == Some(0) {
            return Err(Error::InvalidArgument(
                "the point limit must be at least 1".into(),
            ));
        }
        if self.predictor_order > 2 {
            return Err(Error::InvalidArgument(format!(
                "predictor order must be 0, 1 or 2, got {}",
                self.predictor_order
            )));
        }
        self.chord.validate()?;
        self.newton.validate()
    }
}

/// The tension vectors of a run and the order they are visited in.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Tendons.
    pub n_u: usize,
    /// Tensions (N), row-major (n_points, n_u), in visiting order.
    pub u: Vec<f64>,
    /// Output (grid or sample) index of each visited point.
    pub walk: Vec<usize>,
    /// Points of the whole set (`n_d^n_u` for a grid), of which the walk may be a prefix
    /// (or stretches, see `starts`).
    pub planned: usize,
    /// Visiting positions where a stretch of the walk begins: `[0]` for a whole walk or its
    /// prefix; blocks of the run never span the start of a stretch.
    pub starts: Vec<usize>,
}

impl Plan {
    /// Number of tension vectors.
    pub fn len(&self) -> usize {
        self.walk.len()
    }

    /// True when there is no point.
    pub fn is_empty(&self) -> bool {
        self.walk.is_empty()
    }

    /// Tensions of the `w`-th visited point (N).
    pub fn tensions(&self, w: usize) -> &[f64] {
        &self.u[w * self.n_u..(w + 1) * self.n_u]
    }
}

/// Digits of a serpentine walk position `w` over `n` digits of radix `m` (last digit fastest):
/// a digit runs backwards when the sum of the slower digits is odd, so consecutive positions
/// differ by one in exactly one digit (a reflected Gray code).
pub fn serpentine_digits(mut w: usize, n: usize, m: usize, out: &mut [usize]) {
    for k in (0..n).rev() {
        out[k] = w % m;
        w /= m;
    }
    let mut sum = 0;
    for d in out.iter_mut().take(n) {
        if sum % 2 == 1 {
            *d = m - 1 - *d;
        }
        sum += *d;
    }
}

/// The walk position of digits `v` (inverse of [`serpentine_digits`]).
pub fn serpentine_position(v: &[usize], m: usize) -> usize {
    let mut sum = 0;
    let mut w = 0;
    for &d in v {
        let c = if sum % 2 == 1 { m - 1 - d } else { d };
        w = w * m + c;
        sum += d;
    }
    w
}

/// splitmix64: a small, well-mixed, reproducible generator (no external crate needed).
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Build the tension vectors and the walk for `model`'s tendons; `limit` keeps only the first
/// points of the walk (a grid too large to solve can still be timed on a prefix).
pub fn plan(model: &Model, tensions: &TensionSet, limit: Option<usize>) -> Result<Plan> {
    plan_stretches(model, tensions, limit, 1)
}

/// [`plan`] with the `limit` points of a grid taken as `k = stretches` stretches of the walk
/// ([`ForwardSettings::stretches`]): stretch j starts at walk position `⌊j · n_d^n_u / k⌋`
/// and has `⌊limit / k⌋` points (the first `limit mod k` stretches one more). Sample sets and
/// `stretches = 1` take the walk's first `limit` points.
pub fn plan_stretches(
    model: &Model,
    tensions: &TensionSet,
    limit: Option<usize>,
    stretches: usize,
) -> Result<Plan> {
    let n_u = model.n_actuators();
    if n_u == 0 {
        return Err(Error::InvalidArgument(
            "the scenario has no actuators: there is no input to discretize".into(),
        ));
    }
    let lo: Vec<f64> = model.actuators.iter().map(|t| t.lower()).collect();
    let hi: Vec<f64> = model.actuators.iter().map(|t| t.upper()).collect();
    let too_many = |what: String| {
        Error::InvalidArgument(format!(
            "{what} tension vectors exceed the limit of {MAX_POINTS}: use a smaller --nd or --samples"
        ))
    };
    match *tensions {
        TensionSet::Grid { n_d } => {
            let total = (0..n_u)
                .try_fold(1usize, |a, _| a.checked_mul(n_d))
                .ok_or_else(|| too_many(format!("{n_d}^{n_u}")))?;
            let len = limit.map_or(total, |l| l.min(total));
            if len > MAX_POINTS {
                return Err(too_many(format!("{len} of the {n_d}^{n_u}")));
            }
            let value = |k: usize, i: usize| lo[k] + (hi[k] - lo[k]) * i as f64 / (n_d - 1) as f64;
            // The stretches (start, length) along the walk: one prefix unless the limit cuts
            // the walk into several.
            let spans: Vec<(usize, usize)> = if stretches > 1 && len < total {
                let k = stretches.min(len);
                (0..k)
                    .map(|j| {
                        let start = (j as u128 * total as u128 / k as u128) as usize;
                        (start, len / k + usize::from(j < len % k))
                    })
                    .collect()
            } else {
                vec![(0, len)]
            };
            let mut u = Vec::with_capacity(len * n_u);
            let mut walk = Vec::with_capacity(len);
            let mut starts = Vec::with_capacity(spans.len());
            let mut digits = vec![0usize; n_u];
            for (start, n) in spans {
                starts.push(walk.len());
                for w in start..start + n {
                    serpentine_digits(w, n_u, n_d, &mut digits);
                    walk.push(digits.iter().fold(0usize, |a, &d| a * n_d + d));
                    u.extend(digits.iter().enumerate().map(|(k, &i)| value(k, i)));
                }
            }
            Ok(Plan {
                n_u,
                u,
                walk,
                planned: total,
                starts,
            })
        }
        TensionSet::Samples { count, seed } => {
            if count > MAX_POINTS {
                return Err(too_many(format!("{count}")));
            }
            let mut state = seed;
            let mut u = Vec::with_capacity(count * n_u);
            for _ in 0..count * n_u {
                let k = u.len() % n_u;
                let s = (splitmix64(&mut state) >> 11) as f64 / (1u64 << 53) as f64;
                u.push(lo[k] + (hi[k] - lo[k]) * s);
            }
            Ok(sample_walk(u, n_u, &lo, &hi, limit))
        }
        TensionSet::Sobol { count, seed } | TensionSet::Halton { count, seed } => {
            if count > MAX_POINTS {
                return Err(too_many(format!("{count}")));
            }
            let kind = if matches!(tensions, TensionSet::Sobol { .. }) {
                sequence::Sequence::Sobol
            } else {
                sequence::Sequence::Halton
            };
            let unit = sequence::unit_points(kind, count, n_u, seed)?;
            let u = unit
                .iter()
                .enumerate()
                .map(|(j, s)| {
                    let k = j % n_u;
                    lo[k] + (hi[k] - lo[k]) * s
                })
                .collect();
            Ok(sample_walk(u, n_u, &lo, &hi, limit))
        }
        TensionSet::Points { ref u } => {
            if u.is_empty() || u.len() % n_u != 0 {
                return Err(Error::InvalidArgument(format!(
                    "{} input coordinates are no whole number of vectors of {n_u} inputs",
                    u.len()
                )));
            }
            if u.len() / n_u > MAX_POINTS {
                return Err(too_many(format!("{}", u.len() / n_u)));
            }
            if let Some((j, v)) = u
                .iter()
                .enumerate()
                .find(|&(j, v)| !(*v >= lo[j % n_u] && *v <= hi[j % n_u]))
            {
                return Err(Error::InvalidArgument(format!(
                    "input {} of vector {} is {v}, outside its bounds [{}, {}]",
                    j % n_u + 1,
                    j / n_u,
                    lo[j % n_u],
                    hi[j % n_u]
                )));
            }
            Ok(sample_walk(u.clone(), n_u, &lo, &hi, limit))
        }
    }
}

/// The plan of scattered input vectors `u` (row-major, indexed in order): visit them cell by
/// cell along a serpentine walk of a coarse grid with about one vector per cell, so that
/// consecutive vectors are close; `limit` keeps the first of the walk.
fn sample_walk(u: Vec<f64>, n_u: usize, lo: &[f64], hi: &[f64], limit: Option<usize>) -> Plan {
    let count = u.len() / n_u;
    let m = ((count as f64).powf(1.0 / n_u as f64).ceil() as usize).max(1);
    let mut cell = vec![0usize; n_u];
    let mut keyed: Vec<(usize, usize)> = (0..count)
        .map(|i| {
            for k in 0..n_u {
                let span = hi[k] - lo[k];
                let s = if span > 0.0 {
                    (u[i * n_u + k] - lo[k]) / span
                } else {
                    0.0
                };
                cell[k] = ((s * m as f64) as usize).min(m - 1);
            }
            (serpentine_position(&cell, m), i)
        })
        .collect();
    keyed.sort_unstable();
    keyed.truncate(limit.map_or(count, |l| l.min(count)));
    let walk: Vec<usize> = keyed.into_iter().map(|(_, i)| i).collect();
    let u = walk
        .iter()
        .flat_map(|&i| u[i * n_u..(i + 1) * n_u].iter().copied())
        .collect();
    Plan {
        n_u,
        u,
        walk,
        planned: count,
        starts: vec![0],
    }
}

/// One solved tension vector: a row of `forward.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForwardPoint {
    /// Grid (or sample) index.
    pub index: usize,
    /// Tensions (N).
    pub u: Vec<f64>,
    /// Tip position p_E (m); NaN when the point failed.
    pub p: Vector3<f64>,
    /// Whether an equilibrium was found (relative residual ≤ rtol).
    pub converged: bool,
    /// Linear solves spent on the point (chord or Newton iterations).
    pub iterations: usize,
    /// Final relative residual.
    pub residual: f64,
    /// How it was solved.
    pub solver: SolveKind,
    /// The equilibrium passes through the body itself and the run leaves such points out of
    /// the workspace ([`ForwardSettings::exclude_self_contact`]). Always false without that
    /// setting.
    pub excluded: bool,
}

/// What `forward` reports in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ForwardSummary {
    /// The scenario file.
    pub scenario: Option<PathBuf>,
    /// True when the run was stopped before every point was solved (the points finished
    /// before the stop are kept; `forward --resume` solves the rest).
    pub interrupted: bool,
    /// softreach version.
    pub tool_version: String,
    /// Mesh size.
    pub mesh: MeshSize,
    /// The settings.
    pub settings: ForwardSettings,
    /// How the input vectors were chosen: the grid's `nd`, or the sequence, its size and its
    /// seed.
    pub sampling: Sampling,
    /// Tension vectors of the whole set (`n_d^n_u` for a grid).
    pub planned_points: usize,
    /// Points solved (fewer than planned when `limit` cut the walk: a subgrid).
    pub points: usize,
    /// Points with an equilibrium.
    pub converged: usize,
    /// Points without one.
    pub failures: usize,
    /// Converged points left out of the workspace for self-contact
    /// ([`ForwardSettings::exclude_self_contact`]).
    pub excluded: usize,
    /// Indices of the failed points (the first 1000).
    pub failed_indices: Vec<usize>,
    /// Points per solver kind (chord, newton, rest, failed).
    pub solved_by: std::collections::BTreeMap<String, usize>,
    /// Work counters over all points.
    pub counters: SolveCounters,
    /// Linear solves (Newton or chord iterations) per point solved by this run (the kept
    /// points of a resumed run are not counted).
    pub mean_iterations: f64,
    /// Numeric factorizations in total.
    pub factorizations: usize,
    /// Worker threads used.
    pub threads: usize,
    /// Blocks of the walk.
    pub blocks: usize,
    /// Points kept as they were from the interrupted run this one resumed (0 for a fresh
    /// run); the work counters count the other points only.
    pub kept: usize,
    /// Wall time of the solves (s), set-up of the plan included.
    pub wall_seconds: f64,
    /// Wall time per point solved by this run (s).
    pub seconds_per_point: f64,
}

/// A finished forward run.
#[derive(Debug, Clone)]
pub struct ForwardRun {
    /// The solved points, in grid (or sample) order.
    pub points: Vec<ForwardPoint>,
    /// The summary.
    pub summary: ForwardSummary,
    /// With [`ForwardSettings::keep_states`]: the equilibrium displacements (m, (n_free,)) of
    /// `points[i]`, None where it did not converge or was kept from an interrupted run; else
    /// empty.
    pub states: Vec<Option<Vec<f64>>>,
}

/// Extrapolate from the last equilibria `(u, q)` (newest first) when the walk goes on along
/// a straight line with equal steps; else start from the last equilibrium.
fn predict(hist: &VecDeque<(Vec<f64>, Vec<f64>)>, u: &[f64], order: usize, q: &mut [f64]) {
    let same_step = |a: &[f64], b: &[f64], c: &[f64]| {
        // a − b == b − c, componentwise up to round-off of the grid values.
        a.iter()
            .zip(b)
            .zip(c)
            .all(|((a, b), c)| ((a - b) - (b - c)).abs() <= 1e-9 * (1.0 + a.abs() + b.abs()))
    };
    let n = if hist.len() >= 2 && order >= 1 && same_step(u, &hist[0].0, &hist[1].0) {
        if hist.len() >= 3 && order >= 2 && same_step(&hist[0].0, &hist[1].0, &hist[2].0) {
            3
        } else {
            2
        }
    } else {
        1
    };
    match n {
        3 => {
            let (a, b, c) = (&hist[0].1, &hist[1].1, &hist[2].1);
            for i in 0..q.len() {
                q[i] = 3.0 * a[i] - 3.0 * b[i] + c[i];
            }
        }
        2 => {
            let (a, b) = (&hist[0].1, &hist[1].1);
            for i in 0..q.len() {
                q[i] = 2.0 * a[i] - b[i];
            }
        }
        _ => q.copy_from_slice(&hist[0].1),
    }
}

/// A stretch of the walk solved from rest (a block, or the part of a block an interrupted run
/// left unsolved): its points in walk order, its work, and (with
/// [`ForwardSettings::keep_states`]) its equilibria. `finished` is false when the stop came
/// first: the points are then the stretch's finished prefix.
struct Stretch {
    points: Vec<ForwardPoint>,
    counters: SolveCounters,
    states: Vec<Option<Vec<f64>>>,
    finished: bool,
}

/// A unit of a run's work: points kept from the interrupted run being resumed, or a stretch
/// of the walk to solve from rest.
enum Unit {
    Kept(Vec<ForwardPoint>),
    Solve(std::ops::Range<usize>),
}

/// Cut every block of the walk into the runs of points that `have` holds (kept as they are)
/// and the runs it lacks (each solved from rest).
fn units(
    blocks: &[std::ops::Range<usize>],
    walk: &[usize],
    have: &std::collections::HashMap<usize, &ForwardPoint>,
) -> Vec<Unit> {
    let mut out = Vec::new();
    for b in blocks {
        let mut w = b.start;
        while w < b.end {
            let kept = have.contains_key(&walk[w]);
            let mut e = w + 1;
            while e < b.end && have.contains_key(&walk[e]) == kept {
                e += 1;
            }
            out.push(if kept {
                Unit::Kept(walk[w..e].iter().map(|i| have[i].clone()).collect())
            } else {
                Unit::Solve(w..e)
            });
            w = e;
        }
    }
    out
}

/// Solve one stretch of the walk from rest, sending every finished point to `sink`. Run with
/// the run's stop flag watched ([`crate::stop`]): a point solved while it is set is not an
/// answer, and the stretch ends with the points finished before it.
fn run_block(
    model: &Model,
    settings: &ForwardSettings,
    plan: &Plan,
    block: std::ops::Range<usize>,
    sink: &std::sync::mpsc::Sender<ForwardPoint>,
) -> Result<Stretch> {
    let mut solver = ChordSolver::new(model, settings.newton.clone(), settings.chord.clone())?;
    let mut hist: VecDeque<(Vec<f64>, Vec<f64>)> = VecDeque::with_capacity(4);
    let mut q = vec![0.0; model.n_free];
    let mut out = Vec::with_capacity(block.len());
    let mut states = Vec::new();
    let surface = settings
        .exclude_self_contact
        .then(|| crate::mesh::contact::BoundarySurface::new(&model.mesh));
    let mut finished = true;
    for w in block {
        if crate::stop::requested() {
            finished = false;
            break;
        }
        let idx = plan.walk[w];
        let u = plan.tensions(w);
        if hist.is_empty() {
            q.iter_mut().for_each(|v| *v = 0.0);
        } else {
            predict(&hist, u, settings.predictor_order, &mut q);
        }
        let prev = hist.front().map(|(u0, q0)| (q0.as_slice(), u0.as_slice()));
        let o = solver.solve(model, u, &mut q, prev);
        if crate::stop::requested() {
            finished = false; // the solve may have been cut short: not an answer
            break;
        }
        let converged = o.kind != SolveKind::Failed;
        if settings.keep_states {
            states.push(converged.then(|| q.clone()));
        }
        let p = if converged {
            let mut entry = if hist.len() >= 3 {
                hist.pop_back().expect("three entries")
            } else {
                (Vec::new(), Vec::new())
            };
            entry.0.clear();
            entry.0.extend_from_slice(u);
            entry.1.clear();
            entry.1.extend_from_slice(&q);
            hist.push_front(entry);
            model.effector_position(&q)
        } else {
            Vector3::repeat(f64::NAN)
        };
        let excluded = converged
            && surface
                .as_ref()
                .is_some_and(|s| model.self_contact(s, &q).any());
        let point = ForwardPoint {
            index: idx,
            u: u.to_vec(),
            p,
            converged,
            iterations: o.iterations,
            residual: o.residual,
            solver: o.kind,
            excluded,
        };
        // The receiver is gone only when the caller's thread unwound; nothing to tell then.
        let _ = sink.send(point.clone());
        out.push(point);
    }
    Ok(Stretch {
        points: out,
        counters: solver.counters,
        states,
        finished,
    })
}

/// Run the forward method on `model`.
pub fn run_forward(
    scenario: Option<&Scenario>,
    model: &Model,
    settings: &ForwardSettings,
) -> Result<ForwardRun> {
    resume_forward(
        scenario,
        model,
        settings,
        &[],
        &std::sync::atomic::AtomicBool::new(false),
        &|_, _| {},
    )
}

/// [`run_forward`], resumable and interruptible: the points in `previous` (rows of an
/// interrupted run with the same settings) are kept as they are, only the others are solved.
/// When `stop` becomes true, the run ends within one point's solve per thread and returns
/// every point finished so far with `summary.interrupted` set. `on_point(done, total)` is
/// called after every solved point, on the calling thread.
///
/// The walk's blocks do not depend on what was kept: the part of a block the interrupted run
/// left unsolved starts from rest at its first missing point, where an uninterrupted run
/// would have continued from its predecessor. The rows it gives are the same equilibria to
/// the solver's tolerance, not to the digit (a run interrupted only between whole blocks
/// resumes to the digit).
pub fn resume_forward(
    scenario: Option<&Scenario>,
    model: &Model,
    settings: &ForwardSettings,
    previous: &[ForwardPoint],
    stop: &std::sync::atomic::AtomicBool,
    on_point: &(dyn Fn(usize, usize) + Sync),
) -> Result<ForwardRun> {
    resume_forward_each(
        scenario,
        model,
        settings,
        previous,
        stop,
        &mut |_, done, total| on_point(done, total),
    )
}

/// [`resume_forward`] that hands every solved point to `on_point(point, done, total)` as soon
/// as it is solved (on the calling thread, in the order the points finish), so a caller can
/// save the run's work as it goes
/// ([`ForwardJob`](crate::workspace::forward_job::ForwardJob) checkpoints `forward.csv` this
/// way).
pub fn resume_forward_each(
    scenario: Option<&Scenario>,
    model: &Model,
    settings: &ForwardSettings,
    previous: &[ForwardPoint],
    stop: &std::sync::atomic::AtomicBool,
    on_point: &mut dyn FnMut(&ForwardPoint, usize, usize),
) -> Result<ForwardRun> {
    settings.validate()?;
    let t0 = Instant::now();
    let plan = plan_stretches(
        model,
        &settings.tensions,
        settings.limit,
        settings.stretches,
    )?;
    let planned = plan.planned;
    let walk = &plan.walk;
    let threads = settings.threads.unwrap_or_else(crate::cores);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::InvalidArgument(format!("cannot start {threads} threads: {e}")))?;
    let block_len = settings.block_len_for(walk.len());
    // Blocks of at most `block_len` points within each stretch of the walk.
    let mut blocks: Vec<std::ops::Range<usize>> = Vec::new();
    for (j, &a) in plan.starts.iter().enumerate() {
        let b = plan.starts.get(j + 1).copied().unwrap_or(walk.len());
        blocks.extend((a..b).step_by(block_len).map(|c| c..(c + block_len).min(b)));
    }
    log::info!(
        "forward: {} of {planned} tension vectors, {} blocks on {threads} threads, {} free dofs",
        walk.len(),
        blocks.len(),
        model.n_free
    );
    // Points already solved by the interrupted run being resumed.
    let mut have: std::collections::HashMap<usize, &ForwardPoint> =
        std::collections::HashMap::with_capacity(previous.len());
    for p in previous {
        have.insert(p.index, p);
    }
    let units = units(&blocks, walk, &have);
    let kept: usize = units
        .iter()
        .map(|u| match u {
            Unit::Kept(p) => p.len(),
            Unit::Solve(_) => 0,
        })
        .sum();
    let restarts = units
        .iter()
        .filter(|u| matches!(u, Unit::Solve(r) if !blocks.iter().any(|b| b.start == r.start)))
        .count();
    if kept > 0 {
        log::info!(
            "forward: {kept} points kept from the interrupted run, {} to solve ({restarts} \
             of them start a block's unsolved part from rest)",
            walk.len() - kept
        );
    }
    // The workers watch `halt`, which this thread sets within one poll of `stop` or of a
    // flag it watches itself (see `crate::stop`), so a caller's Ctrl-C reaches the pool.
    let halt = std::sync::atomic::AtomicBool::new(false);
    let solve_all = |sink: &std::sync::mpsc::Sender<ForwardPoint>| -> Vec<Result<Stretch>> {
        pool.install(|| {
            units
                .par_iter()
                .map(|u| match u {
                    Unit::Kept(points) => Ok(Stretch {
                        points: points.clone(),
                        counters: SolveCounters::default(),
                        states: Vec::new(),
                        finished: true,
                    }),
                    Unit::Solve(r) => crate::stop::watching(&halt, || {
                        run_block(model, settings, &plan, r.clone(), sink)
                    }),
                })
                .collect()
        })
    };
    let total = walk.len();
    let results: Vec<Result<Stretch>> = std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::channel::<ForwardPoint>();
        let worker = scope.spawn(move || solve_all(&tx));
        let mut done = kept;
        loop {
            if stop.load(Ordering::Relaxed) || crate::stop::requested() {
                halt.store(true, Ordering::Relaxed);
            }
            match rx.recv_timeout(crate::stop::POLL) {
                Ok(p) => {
                    done += 1;
                    if done * 20 / total != (done - 1) * 20 / total {
                        log::info!(
                            "forward: {done}/{total} points ({}%), {:.1} s",
                            done * 100 / total,
                            t0.elapsed().as_secs_f64()
                        );
                    }
                    on_point(&p, done, total);
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => continue,
                // Every sender is gone: the workers are done.
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        worker
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    });
    let mut rows: Vec<(ForwardPoint, Option<Vec<f64>>)> = Vec::with_capacity(walk.len());
    let mut counters = SolveCounters::default();
    let mut interrupted = false;
    for r in results {
        let s = r?;
        let q = s
            .states
            .into_iter()
            .map(Some)
            .chain(std::iter::repeat(None));
        rows.extend(s.points.into_iter().zip(q).map(|(p, q)| (p, q.flatten())));
        counters.add(&s.counters);
        interrupted |= !s.finished;
    }
    rows.sort_unstable_by_key(|(p, _)| p.index);
    let (points, states): (Vec<ForwardPoint>, Vec<Option<Vec<f64>>>) = rows.into_iter().unzip();
    let states = if settings.keep_states {
        states
    } else {
        Vec::new()
    };
    let wall = t0.elapsed().as_secs_f64();
    let failed: Vec<usize> = points
        .iter()
        .filter(|p| !p.converged)
        .map(|p| p.index)
        .collect();
    let mut solved_by = std::collections::BTreeMap::new();
    for p in &points {
        *solved_by.entry(p.solver.as_str().to_string()).or_insert(0) += 1;
    }
    let n = points.len();
    let summary = ForwardSummary {
        scenario: scenario.and_then(|s| s.path.clone()),
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        mesh: mesh_size(model),
        settings: ForwardSettings {
            block_len,
            ..settings.clone()
        },
        sampling: settings.tensions.sampling(),
        planned_points: planned,
        points: n,
        converged: n - failed.len(),
        failures: failed.len(),
        excluded: points.iter().filter(|p| p.excluded).count(),
        failed_indices: failed.iter().take(1000).copied().collect(),
        solved_by,
        counters,
        mean_iterations: counters.iterations as f64 / (n - kept).max(1) as f64,
        factorizations: counters.factorizations,
        threads,
        blocks: blocks.len(),
        kept,
        interrupted,
        wall_seconds: wall,
        seconds_per_point: wall / (n - kept).max(1) as f64,
    };
    log::info!(
        "forward: {n} points in {wall:.2} s ({} failed, {} factorizations, {:.2} iterations per point)",
        failed.len(),
        counters.factorizations,
        summary.mean_iterations
    );
    Ok(ForwardRun {
        points,
        summary,
        states,
    })
}

/// CSV header for `n_u` tensions.
pub fn csv_header(n_u: usize) -> String {
    let mut h = String::from("index");
    for k in 1..=n_u {
        h.push_str(&format!(",u{k}"));
    }
    h.push_str(",px,py,pz,converged,iterations,residual,solver,excluded");
    h
}

impl ForwardPoint {
    /// The CSV row (full precision, shortest round-trip form).
    pub fn csv_row(&self) -> String {
        let mut s = self.index.to_string();
        for u in &self.u {
            s.push_str(&format!(",{u:e}"));
        }
        s.push_str(&format!(
            ",{:e},{:e},{:e},{},{},{:e},{},{}",
            self.p.x,
            self.p.y,
            self.p.z,
            self.converged,
            self.iterations,
            self.residual,
            self.solver.as_str(),
            u8::from(self.excluded)
        ));
        s
    }
}

/// Write `points` (in the order given: index order for a whole run) as `forward.csv` at
/// `path`, atomically: a reader sees the old file or the new one, never half of one.
pub fn write_forward_csv(path: &Path, points: &[ForwardPoint], n_u: usize) -> Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "{}", csv_header(n_u))?;
        for p in points {
            writeln!(w, "{}", p.csv_row())?;
        }
        Ok(())
    })
}

/// Write `forward.csv`, `forward.vtp` and `summary.json` into `dir` (created if needed), each
/// atomically. Failed points stay in the CSV (NaN position) and are left out of the `.vtp`.
pub fn write_forward_outputs(dir: &Path, run: &ForwardRun) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let n_u = run.summary.mesh.actuators;
    write_forward_csv(&dir.join("forward.csv"), &run.points, n_u)?;
    // The workspace points: converged and not excluded.
    let ok: Vec<&ForwardPoint> = run
        .points
        .iter()
        .filter(|p| p.converged && !p.excluded)
        .collect();
    let pts: Vec<Vector3<f64>> = ok.iter().map(|p| p.p).collect();
    let us: Vec<Vec<f64>> = (0..n_u)
        .map(|k| ok.iter().map(|p| p.u[k]).collect())
        .collect();
    let names: Vec<String> = (1..=n_u).map(|k| format!("u{k}")).collect();
    let iters: Vec<f64> = ok.iter().map(|p| p.iterations as f64).collect();
    let index: Vec<f64> = ok.iter().map(|p| p.index as f64).collect();
    let mut fields = vec![
        PointField::Scalar("index", &index),
        PointField::Scalar("iterations", &iters),
    ];
    for k in 0..n_u {
        fields.push(PointField::Scalar(&names[k], &us[k]));
    }
    write_vtp_points(&dir.join("forward.vtp"), &pts, &fields)?;
    let json = serde_json::to_string_pretty(&run.summary).map_err(|e| {
        Error::internal(
            format!("summary.json: {e}"),
            "the forward summary to serialize as JSON",
        )
    })?;
    write_atomic(&dir.join("summary.json"), |w| w.write_all(json.as_bytes()))
}

/// Read `forward.csv` back. Errors name the file, line and column.
pub fn read_forward_csv(path: &Path) -> Result<Vec<ForwardPoint>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad =
        |line: usize, msg: String| Error::mesh_parse(Some(path.to_path_buf()), Some(line), msg);
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(bad(1, "empty file: expected the forward.csv header".into()));
    };
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let find = |name: &str| cols.iter().position(|c| *c == name);
    let need = [
        "index",
        "px",
        "py",
        "pz",
        "converged",
        "iterations",
        "residual",
    ];
    let idx: Vec<usize> = need
        .iter()
        .map(|n| find(n).ok_or_else(|| bad(1, format!("header has no `{n}` column: `{header}`"))))
        .collect::<Result<_>>()?;
    let u_cols: Vec<usize> = (1..).map_while(|k| find(&format!("u{k}"))).collect();
    let i_solver = find("solver");
    // Written since the self-contact option; older files have no such column.
    let i_excluded = find("excluded");
    let mut out = Vec::new();
    for (n, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != cols.len() {
            return Err(bad(
                n + 1,
                format!("expected {} fields, found {}", cols.len(), f.len()),
            ));
        }
        let field_err = |i: usize, what: &str| {
            bad(
                n + 1,
                format!("column {} (`{}`): `{}` is not {what}", i + 1, cols[i], f[i]),
            )
        };
        let num =
            |i: usize| -> Result<f64> { f[i].parse::<f64>().map_err(|_| field_err(i, "a number")) };
        let converged = f[idx[4]]
            .parse::<bool>()
            .map_err(|_| field_err(idx[4], "true or false"))?;
        let p = Vector3::new(num(idx[1])?, num(idx[2])?, num(idx[3])?);
        if converged && !p.iter().all(|c| c.is_finite()) {
            return Err(field_err(idx[1], "a finite position of a converged point"));
        }
        let solver = match i_solver.map(|i| f[i]) {
            Some("chord") => SolveKind::Chord,
            Some("newton") => SolveKind::Newton,
            Some("rest") => SolveKind::Rest,
            Some("failed") => SolveKind::Failed,
            None if converged => SolveKind::Newton,
            None => SolveKind::Failed,
            Some(_) => return Err(field_err(i_solver.unwrap_or(0), "a solver kind")),
        };
        out.push(ForwardPoint {
            index: f[idx[0]]
                .parse()
                .map_err(|_| field_err(idx[0], "an index"))?,
            u: u_cols.iter().map(|&i| num(i)).collect::<Result<_>>()?,
            p,
            converged,
            iterations: f[idx[5]]
                .parse()
                .map_err(|_| field_err(idx[5], "a count"))?,
            residual: num(idx[6])?,
            solver,
            excluded: match i_excluded.map(|i| f[i]) {
                None | Some("0") | Some("false") => false,
                Some("1") | Some("true") => true,
                Some(_) => return Err(field_err(i_excluded.unwrap_or(0), "0 or 1")),
            },
        });
    }
    if out.is_empty() {
        return Err(bad(2, "no data rows".into()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serpentine_walk_is_a_gray_code_and_inverts() {
        for (n, m) in [(1usize, 5usize), (2, 4), (3, 3), (4, 2), (3, 4)] {
            let total = m.pow(n as u32);
            let mut prev = vec![0usize; n];
            let mut d = vec![0usize; n];
            let mut seen = vec![false; total];
            for w in 0..total {
                serpentine_digits(w, n, m, &mut d);
                assert_eq!(serpentine_position(&d, m), w);
                let idx = d.iter().fold(0, |a, &x| a * m + x);
                assert!(!seen[idx]);
                seen[idx] = true;
                if w > 0 {
                    let steps: usize = d.iter().zip(&prev).map(|(a, b)| a.abs_diff(*b)).sum();
                    assert_eq!(steps, 1, "n {n} m {m} w {w}: {prev:?} -> {d:?}");
                }
                prev.copy_from_slice(&d);
            }
        }
    }

    #[test]
    fn predictor_is_exact_for_quadratics() {
        let f = |t: f64| vec![1.0 + 2.0 * t - 0.5 * t * t, t * t];
        let mut hist = VecDeque::new();
        for t in [2.0, 1.0, 0.0] {
            hist.push_back((vec![t, 7.0], f(t)));
        }
        let mut q = vec![0.0; 2];
        predict(&hist, &[3.0, 7.0], 2, &mut q);
        assert!(q.iter().zip(f(3.0)).all(|(a, b)| (a - b).abs() < 1e-12));
        // A turn of the walk: no extrapolation.
        predict(&hist, &[2.0, 8.0], 2, &mut q);
        assert_eq!(q, f(2.0));
    }
}
