//! The least clearance of a design's members over the continuous workspace
//! (docs/model.md Sect. 7), found as the certified f1 is (`run::certify`): a dense sweep,
//! then a local refinement. Pure geometry: a pose costs microseconds.
//!
//! 1. **Sweep**: the workspace boundary every [`RIM_STEP_DEG`] of its parameter (the cone's rim
//!    every 3 degrees of azimuth) and [`RINGS`] rings inside it (for a box: a grid). Each pair's
//!    least value over the sweep is kept; a pair is skipped at a pose where its bounding
//!    spheres, or its separating-axis gap (both lower bounds of the clearance), show it cannot
//!    come below what is already known or below the caller's `threshold`.
//! 2. **Refinement**: every pair whose sweep minimum lies below `threshold` plus what the pose
//!    may change between samples (the members' reach times the sweep's spacing) is refined by
//!    a compass search inside the workspace from its worst sample, and along the boundary
//!    when that sample lies on it.
//!
//! The clearance of two boxes is 1-Lipschitz in a rigid motion of either, so between sweep
//! samples it can fall by at most the reach times the angle moved; the refinement starts
//! wherever that could bring a pair below the threshold.

use crate::geometry::{signed_distance_below, Obb};
use crate::kinematics::workspace::{Space, COMPASS_DIRS};
use crate::kinematics::{Pose, Workspace};
use nalgebra::Vector3;

use super::solids::{orbit, rule_pairs, Solids};
use super::Design;
use std::sync::Arc;

/// Spacing of the boundary sweep, in degrees of the boundary parameter (360 = once around).
pub const RIM_STEP_DEG: f64 = 3.0;
/// Rings of the interior sweep (the box: grid lines per side).
pub const RINGS: usize = 4;
/// Pairs whose sweep minimum lies within this of the threshold are refined [m]. Between two
/// boundary samples (3 degrees of azimuth, about 0.8 degrees of tilt change to the nearer
/// one) no point of a member moves more than about 3 mm; between the interior rings more
/// could, but a clearance that dips inside the workspace away from the rim by more than this
/// between rings is not what these members do (the least clearance of every rule pair of the
/// shipped designs lies on the rim: `tests/clearance.rs` checks the search against a dense
/// polar grid). The report's table refines every pair.
pub const REFINE_MARGIN: f64 = 0.003;
/// Halvings of the compass step (from half the sweep's spacing).
const SHRINKS: u32 = 12;
const MOVES: usize = 60;

/// A pair's least clearance and where.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairMinimum {
    /// Member indices (`solids::MEMBERS`).
    pub pair: (usize, usize),
    /// Least signed clearance found [m] (negative: the members overlap by that depth).
    pub clearance: f64,
    pub pose: Pose,
    /// Whether the search refined it (else the sweep's value, known to stay above the
    /// threshold).
    pub refined: bool,
}

/// The sweep and search over one workspace (built once per study).
#[derive(Clone, Debug)]
pub struct ClearanceSearch {
    space: Space,
    /// Sweep points in search coordinates, with their poses; `rim[k]` says whether on the
    /// boundary (its boundary parameter).
    points: Vec<([f64; 2], Pose, Option<f64>)>,
    /// The sweep's spacing as an angle bound [rad]: no pose is farther from a sample.
    spacing_rad: f64,
    step: [f64; 2],
    pairs: Vec<(usize, usize)>,
    /// A coarse grid of poses covering the workspace within `coarse_spacing_rad` (the far
    /// pairs' test), as the rotations of A and B there ([`Trig`]).
    coarse_turns: Vec<Trig>,
    coarse_spacing_rad: f64,
    /// The pairs searched: one of each mirror orbit where the workspace is symmetric (every
    /// design is, `solids::orbit`), else all.
    reps: Vec<(usize, usize)>,
    /// For every pair: its representative (index into `reps`) and the image of the orbit it
    /// is (0 identity, 1 y mirror, 2 x mirror, 3 both).
    image_of: Vec<(usize, usize)>,
    /// The largest |theta1|, |theta2| of the sweep's points (bounding how a link's shift
    /// differs between two designs, [`Solids::member_shift`]).
    tilt: [f64; 2],
    /// The rotations of A and B at every sweep point (computed once), as their sines and
    /// cosines ([`Trig`]: 32 bytes a point where the two matrices take 144; the sweeps read
    /// them right after the model's solves have taken the caches).
    turns: Vec<Trig>,
}

/// The sines and cosines `[s1, c1, s2, c2]` of theta1 and theta2 at a pose, from which
/// [`turns_of`] builds the rotations of A and B.
type Trig = [f64; 4];

/// The sines and cosines of `pose`'s angles ([`Trig`]).
fn trig(pose: Pose) -> Trig {
    let ((s1, c1), (s2, c2)) = (pose.theta1.sin_cos(), pose.theta2.sin_cos());
    [s1, c1, s2, c2]
}

/// The rotations of A (about x) and B (about y) from their angles' sines and cosines, as
/// `kinematics::rx` and `ry` build them from the same numbers (bit for bit:
/// [`Solids::rotations`]).
#[inline]
fn turns_of([s1, c1, s2, c2]: Trig) -> Turns {
    (
        nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, c1, -s1, 0.0, s1, c1),
        nalgebra::Matrix3::new(c2, 0.0, s2, 0.0, 1.0, 0.0, -s2, 0.0, c2),
    )
}

type Turns = (nalgebra::Matrix3<f64>, nalgebra::Matrix3<f64>);

/// What the last sweep of each representative pair showed, kept so that the sweeps of
/// later designs can skip the pairs (and the points) it proves clear
/// ([`ClearanceSearch::refined`]). Any set of traces gives the same results; nearer ones
/// make them cheaper.
#[derive(Clone, Debug, Default)]
pub struct SweepTraces {
    pairs: Vec<Option<PairTrace>>,
    /// The latest full sweeps, whose bounds are the pairs' values wherever these are below
    /// the refinement limit plus [`TRACK_EXTRA`] (closing far pairs for designs around).
    full: std::collections::VecDeque<PairTraces>,
    /// The rotations of A and B at the boundary parameters the rim refinement polled: the
    /// refinement of near designs polls the same parameters (a compass from the same sweep
    /// point), and the pose's trigonometry is most of a poll's cost. The same parameter gives
    /// the same rotations, bit for bit.
    rim: RimTurns,
    /// The traced designs' members' vertices at home, found when a shift first needs them
    /// ([`Solids::member_shift`]; dropped with the last trace of their design).
    vertices: Vec<(Arc<Solids>, Box<TracedVertices>)>,
}

type TracedVertices = [Option<[Vector3<f64>; 8]>; 23];

/// Rotations of A and B by boundary parameter (its bits), at most [`RIM_TURNS`] kept, each
/// as the sines and cosines of theta1 and theta2 (32 bytes, where the two matrices take 144:
/// a run polls about 1500 parameters, and the smaller table stays in the cache that the FE
/// solves between two tests share; the matrices are rebuilt from the same numbers as
/// `kinematics::rx` and `ry` build them, bit for bit).
#[derive(Clone, Debug, Default)]
struct RimTurns(crate::bits::BitsMap<u64, Trig>);

/// Boundary parameters whose rotations are kept (about 0.3 MB full, with the keys and the
/// table's spare capacity).
const RIM_TURNS: usize = 4096;

impl RimTurns {
    fn get(&mut self, t: f64, space: &Space) -> Turns {
        if self.0.len() >= RIM_TURNS {
            self.0.clear();
        }
        turns_of(
            *self
                .0
                .entry(t.to_bits())
                .or_insert_with(|| trig(rim_pose(space, t))),
        )
    }
}

/// The pose a poll at boundary parameter `t` places the members at.
fn rim_pose(space: &Space, t: f64) -> Pose {
    space.pose(space.project(space.boundary(t)))
}

/// The rotations of A and B at boundary parameter `t`.
fn rim_turns(space: &Space, t: f64) -> Turns {
    Solids::rotations(rim_pose(space, t))
}

/// Every representative pair's trace at one design.
type PairTraces = Arc<Vec<PairTrace>>;

/// Full sweeps kept.
const FULL_SWEEPS: usize = 4;
/// A full sweep keeps the values up to this above the refinement limit [m].
const TRACK_EXTRA: f64 = 0.02;

/// One pair's sweep at one design.
#[derive(Clone, Debug)]
struct PairTrace {
    /// The design's solids (shared by the pairs swept with it).
    solids: Arc<Solids>,
    /// A lower bound of the pair's value at every sweep point [m].
    at: Arc<Vec<f64>>,
    /// The least of them: a lower bound of the pair's least value over the sweep [m].
    lower: f64,
}

/// A pair's bounds from earlier sweeps: a full sweep's and its own last one's, each with how
/// much the pair can differ from it here. Its lower bound of the pair's value at sweep point
/// `k` is `full[k] - s`, or the larger of that and `own[k] - s_own`.
struct Prior<'a> {
    full: (&'a [f64], f64),
    own: Option<(&'a [f64], f64)>,
}

impl PairTrace {
    fn new(solids: &Arc<Solids>, at: Vec<f64>) -> Self {
        PairTrace {
            solids: solids.clone(),
            lower: at.iter().copied().fold(f64::INFINITY, f64::min),
            at: Arc::new(at),
        }
    }
}

/// What a sweep found: the pairs' minima, and per pair a lower bound of its value at every
/// sweep point (each pair's own vector: it becomes the pair's trace as it is).
struct Sweep {
    minima: Vec<PairMinimum>,
    at: Vec<Vec<f64>>,
}

/// Rounding allowance of the bound between two designs [m].
const SHIFT_EPS: f64 = 1e-9;

impl ClearanceSearch {
    /// The search over `ws` for the rule pairs (`solids::rule_pairs`).
    pub fn new(ws: &Workspace) -> Self {
        Self::for_pairs(ws, rule_pairs())
    }

    /// The search for any set of member pairs.
    pub fn for_pairs(ws: &Workspace, pairs: Vec<(usize, usize)>) -> Self {
        let space = Space::of(ws);
        let mut points = Vec::new();
        let nrim = (360.0 / RIM_STEP_DEG).round() as usize;
        for k in 0..nrim {
            let t = k as f64 / nrim as f64;
            let u = space.boundary(t);
            points.push((u, space.pose(u), Some(t)));
        }
        let (spacing_rad, step) = match space {
            Space::Disk { s, .. } => {
                for ring in 0..RINGS {
                    let r = s * ring as f64 / RINGS as f64;
                    let n = (6 * ring).max(1);
                    for k in 0..n {
                        let phi = std::f64::consts::TAU * k as f64 / n as f64;
                        let u = [r * phi.cos(), r * phi.sin()];
                        points.push((u, space.pose(u), None));
                    }
                }
                // ring spacing s / RINGS in w; the rim's chord; dw ~ d angle near the cone
                let h = s / RINGS as f64;
                let chord = s * (RIM_STEP_DEG.to_radians());
                (h.max(chord) * 1.2, [0.5 * h, 0.5 * h])
            }
            Space::Rect { lo, hi, .. } => {
                let n = RINGS + 1;
                for i in 1..n {
                    for j in 1..n {
                        let u = [
                            lo[0] + (hi[0] - lo[0]) * i as f64 / n as f64,
                            lo[1] + (hi[1] - lo[1]) * j as f64 / n as f64,
                        ];
                        points.push((u, space.pose(u), None));
                    }
                }
                let h = [(hi[0] - lo[0]) / n as f64, (hi[1] - lo[1]) / n as f64];
                (h[0].hypot(h[1]), [0.5 * h[0], 0.5 * h[1]])
            }
        };
        // the coarse cover: the workspace's bounding box in (theta1, theta2) on a 5 x 5 grid
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for (_, p, _) in &points {
            lo = [lo[0].min(p.theta1), lo[1].min(p.theta2)];
            hi = [hi[0].max(p.theta1), hi[1].max(p.theta2)];
        }
        let nc = 5;
        let mut coarse = Vec::with_capacity(nc * nc);
        for i in 0..nc {
            for j in 0..nc {
                let t1 = lo[0] + (hi[0] - lo[0]) * i as f64 / (nc - 1) as f64;
                let t2 = lo[1] + (hi[1] - lo[1]) * j as f64 / (nc - 1) as f64;
                coarse.push(Pose::new(t1, t2));
            }
        }
        // no pose of the box is farther than half a cell diagonal from a grid point
        let coarse_spacing_rad =
            0.5 * ((hi[0] - lo[0]) / (nc - 1) as f64).hypot((hi[1] - lo[1]) / (nc - 1) as f64);
        let symmetric = match space {
            Space::Disk { .. } => true,
            Space::Rect { lo, hi, .. } => {
                (0..2).all(|k| (lo[k] + hi[k]).abs() <= 1e-12 * (hi[k] - lo[k]).abs().max(1e-12))
            }
        };
        let mut reps: Vec<(usize, usize)> = Vec::new();
        let mut image_of = Vec::with_capacity(pairs.len());
        let probe = Pose::new(0.1, 0.2);
        for &p in &pairs {
            let images = orbit(p, probe);
            let found = symmetric
                .then(|| {
                    reps.iter().enumerate().find_map(|(r, &rep)| {
                        orbit(rep, probe)
                            .iter()
                            .position(|(q, _)| *q == p)
                            .map(|k| (r, k))
                    })
                })
                .flatten();
            match found {
                Some(f) if images.iter().all(|(q, _)| pairs.contains(q)) => image_of.push(f),
                _ => {
                    image_of.push((reps.len(), 0));
                    reps.push(p);
                }
            }
        }
        let tilt = points.iter().fold([0.0f64; 2], |t, (_, p, _)| {
            [t[0].max(p.theta1.abs()), t[1].max(p.theta2.abs())]
        });
        ClearanceSearch {
            tilt,
            turns: points.iter().map(|(_, p, _)| trig(*p)).collect(),
            coarse_turns: coarse.iter().map(|p| trig(*p)).collect(),
            space,
            points,
            spacing_rad,
            step,
            pairs,
            coarse_spacing_rad,
            reps,
            image_of,
        }
    }

    pub fn pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    pub fn space(&self) -> &Space {
        &self.space
    }

    /// The least clearance of every pair over the workspace, each refined.
    pub fn all_pairs(&self, design: &Design) -> Vec<PairMinimum> {
        self.search(design, f64::INFINITY)
    }

    /// Every pair's least clearance, refined where it may come below `threshold` [m]; the
    /// others carry their sweep value (above `threshold` wherever the pose goes).
    pub fn search(&self, design: &Design, threshold: f64) -> Vec<PairMinimum> {
        let reps = self
            .search_pairs(
                &Solids::new(design),
                threshold,
                &self.reps,
                0.0,
                &[],
                None,
                true,
            )
            .minima;
        self.pairs
            .iter()
            .zip(&self.image_of)
            .map(|(&p, &(r, k))| {
                let m = reps[r];
                PairMinimum {
                    pair: p,
                    pose: orbit(m.pair, m.pose)[k].1,
                    ..m
                }
            })
            .collect()
    }

    /// The pairs [`Self::search`] refines, with their minima, bit for bit as it finds them,
    /// at a fraction of its cost after the sweeps recorded in `traces`, which it updates.
    /// What a pair's clearance can differ between two designs at any pose is bounded by its
    /// members' shifts ([`Solids::member_shift`]): a pair whose last sweep's least bound,
    /// less that, stays above the refinement limit is one the search would not refine, and
    /// is not swept; the others are swept skipping the points where their last sweep's bound,
    /// less that, shows them above what the sweep has already found. The pairs come in the
    /// order of [`Self::pairs`].
    ///
    /// "Bit for bit" up to ties within rounding: the sweep's skips are valid bounds only to
    /// rounding, so where a pair's value is the same at many points (a pair that moves as
    /// one body), the plain sweep may skip its least point by 1e-18 m and refine from another
    /// (measured: links touching B at 1e-11 m over the whole workspace). The pair's least
    /// clearance is then the same, its pose another of its minima.
    pub fn refined(
        &self,
        design: &Design,
        threshold: f64,
        traces: &mut SweepTraces,
    ) -> Vec<PairMinimum> {
        let solids = Arc::new(Solids::new(design));
        let limit = self.limit(&solids, threshold);
        let nrep = self.reps.len();
        traces.pairs.resize(nrep, None);
        // Member shifts from each traced design (few distinct ones), computed when needed
        // from the members' vertices: this design's found once for all traces, the traced
        // designs' kept from test to test while a trace holds them (most of a shift's cost).
        let mut traced = std::mem::take(&mut traces.vertices);
        traced.retain(|(s, _)| Arc::strong_count(s) > 1);
        let mut mine: [Option<[Vector3<f64>; 8]>; 23] = [None; 23];
        // (per traced design met in this test: its index in `traced`, the shifts found)
        let mut shifts: Vec<(usize, [Option<f64>; 23])> = Vec::new();
        let mut shift = |t: &PairTrace, q: usize| -> f64 {
            let row = match shifts
                .iter()
                .position(|(v, _)| Arc::ptr_eq(&traced[*v].0, &t.solids))
            {
                Some(r) => r,
                None => {
                    let v = match traced.iter().position(|(s, _)| Arc::ptr_eq(s, &t.solids)) {
                        Some(v) => v,
                        None => {
                            traced.push((Arc::clone(&t.solids), Box::new([None; 23])));
                            traced.len() - 1
                        }
                    };
                    shifts.push((v, [None; 23]));
                    shifts.len() - 1
                }
            };
            let (i, j) = self.reps[q];
            let mut of = |m: usize| {
                let (v, known) = &mut shifts[row];
                *known[m].get_or_insert_with(|| {
                    let theirs = *mine[m].get_or_insert_with(|| solids.home()[m].vertices());
                    let old = traced[*v].1[m].get_or_insert_with(|| t.solids.home()[m].vertices());
                    t.solids.member_shift(&solids, m, self.tilt, old, &theirs)
                })
            };
            of(i) + of(j)
        };
        // a pair is closed where some trace, less the shift, keeps it above the limit; the
        // full sweep that closes most is the one whose bounds the open pairs use too
        let closes = |t: &PairTrace, s: f64| t.lower - s - SHIFT_EPS >= limit;
        // (the newest first; the first that leaves few open will do)
        let mut chosen: Option<(usize, Vec<f64>, usize)> = None;
        for (n, f) in traces.full.iter().enumerate().rev() {
            let s: Vec<f64> = (0..nrep).map(|q| shift(&f[q], q)).collect();
            let open = (0..nrep).filter(|&q| !closes(&f[q], s[q])).count();
            if chosen.as_ref().is_none_or(|c| open < c.2) {
                chosen = Some((n, s, open));
            }
            if 3 * open <= nrep {
                break;
            }
        }
        // the pairs left open, with their own last sweep's shift where they have one
        let mut open: Vec<(usize, Option<f64>)> = Vec::new();
        for q in 0..nrep {
            let by_full = chosen
                .as_ref()
                .is_some_and(|(n, s, _)| closes(&traces.full[*n][q], s[q]));
            if by_full {
                continue;
            }
            let own = traces.pairs[q].as_ref().map(|t| (t, shift(t, q)));
            if !own.is_some_and(|(t, s)| closes(t, s)) {
                open.push((q, own.map(|(_, s)| s)));
            }
        }
        traces.vertices = traced;
        let full = chosen.is_none() || 3 * open.len() > nrep;
        let sweep = if full {
            let s = self.search_pairs(
                &solids,
                threshold,
                &self.reps,
                TRACK_EXTRA,
                &[],
                Some(&mut traces.rim),
                false,
            );
            let all: Vec<PairTrace> =
                s.at.into_iter()
                    .map(|at| PairTrace::new(&solids, at))
                    .collect();
            traces.pairs = all.iter().cloned().map(Some).collect();
            if traces.full.len() >= FULL_SWEEPS {
                traces.full.pop_front();
            }
            traces.full.push_back(Arc::new(all));
            s.minima
        } else {
            // the open pairs' bounds: the better of their own last sweep's and the full one's
            let (n, s, _) = chosen.as_ref().expect("a full sweep");
            let prior: Vec<Option<Prior>> = open
                .iter()
                .map(|&(q, so)| {
                    Some(Prior {
                        full: (&traces.full[*n][q].at, s[q]),
                        own: traces.pairs[q]
                            .as_ref()
                            .zip(so)
                            .map(|(t, so)| (&t.at[..], so)),
                    })
                })
                .collect();
            let pairs: Vec<_> = open.iter().map(|&(q, _)| self.reps[q]).collect();
            let sw = self.search_pairs(
                &solids,
                threshold,
                &pairs,
                0.0,
                &prior,
                Some(&mut traces.rim),
                false,
            );
            for (&(q, _), at) in open.iter().zip(sw.at) {
                traces.pairs[q] = Some(PairTrace::new(&solids, at));
            }
            sw.minima
        };
        let reps: Vec<usize> = if full {
            (0..nrep).collect()
        } else {
            open.iter().map(|&(q, _)| q).collect()
        };
        let mut found = vec![None; nrep];
        for (q, m) in reps.into_iter().zip(sweep) {
            found[q] = Some(m);
        }
        self.pairs
            .iter()
            .zip(&self.image_of)
            .filter_map(|(&p, &(r, k))| {
                let m = found[r].filter(|m: &PairMinimum| m.refined)?;
                Some(PairMinimum {
                    pair: p,
                    pose: orbit(m.pair, m.pose)[k].1,
                    ..m
                })
            })
            .collect()
    }

    /// The sweep value below which a pair is refined: `threshold` plus what the pose may
    /// change between samples.
    fn limit(&self, solids: &Solids, threshold: f64) -> f64 {
        if threshold.is_finite() {
            threshold + REFINE_MARGIN.min(2.0 * solids.reach() * self.spacing_rad)
        } else {
            threshold
        }
    }

    /// Whether `pair` is searched for itself (not as the mirror image of another).
    pub fn is_representative(&self, pair: (usize, usize)) -> bool {
        self.reps.contains(&pair)
    }

    /// The search of `pairs`, each on its own (a pair's result does not depend on the others
    /// searched with it). `prior[q]`, where given, is a lower bound of pair q's value at every
    /// sweep point: the sweep skips the points it shows above what the sweep has found (which
    /// leaves the result as it is). Besides the minima it returns every point's lower bound
    /// per pair; with `track_extra > 0` these are the values themselves wherever they are
    /// below the refinement limit plus `track_extra` (a full sweep's, which closes far pairs
    /// for the designs around). A pair the sweep never finds below the limit gets its value
    /// at one pose where `clear_values` (the report's table), else infinity (the exact test
    /// keeps only the refined pairs).
    #[allow(clippy::too_many_arguments)]
    fn search_pairs(
        &self,
        solids: &Solids,
        threshold: f64,
        pairs: &[(usize, usize)],
        track_extra: f64,
        prior: &[Option<Prior>],
        mut rim: Option<&mut RimTurns>,
        clear_values: bool,
    ) -> Sweep {
        let np = pairs.len();
        if np == 0 {
            // (a partial sweep whose pairs the priors all closed)
            return Sweep {
                minima: vec![],
                at: vec![],
            };
        }
        let mut best = vec![(f64::INFINITY, 0usize); np];
        // between samples a clearance falls by at most reach * spacing
        let reach = solids.reach();
        let limit = self.limit(solids, threshold);
        let track = limit + track_extra;
        // Pairs whose bounding spheres stay apart by more than the tracking limit at every
        // pose of a coarse grid, less what the spheres can move between its points, are never
        // close: they skip the sweep (their value is then taken at one pose).
        // (A sweep with priors sweeps only pairs the priors could not close: none is far.) The
        // grid is taken pose by pose, each member placed once a pose where a pair still far
        // needs it, on the stack: the grid's boxes of every member would be 70 kB written.
        let mut far = vec![prior.is_empty(); np];
        if prior.is_empty() {
            let slack = 2.0 * reach * self.coarse_spacing_rad;
            for t in &self.coarse_turns {
                let (ra, rb) = &turns_of(*t);
                let mut boxes: [Option<Obb>; 23] = [None; 23];
                for (q, &(i, j)) in pairs.iter().enumerate() {
                    if far[q] {
                        let bi = *boxes[i].get_or_insert_with(|| solids.member_turned(i, ra, rb));
                        let bj = *boxes[j].get_or_insert_with(|| solids.member_turned(j, ra, rb));
                        far[q] = crate::geometry::sphere_bound(&bi, &bj) - slack >= track;
                    }
                }
            }
        }
        let npts = self.points.len();
        // A pair last seen at least `lb` apart at pose p0 cannot come below `cut` before its
        // members have moved by lb - cut: each member follows one angle (A theta1, B theta2,
        // a link its joint's) and moves by at most its reach times that angle's change. Such
        // poses are skipped, and a member's box is placed only when a pair needs it.
        let reach_of: Vec<(usize, f64)> = (0..23).map(|m| solids.member_reach(m)).collect();
        let at = if !prior.is_empty() {
            // (priors come with the partial sweeps only, which track nothing beyond the limit)
            debug_assert!(track_extra == 0.0, "a sweep with priors tracks no extra");
            self.sweep_with_priors(solids, pairs, prior, limit, &reach_of, &mut best)
        } else {
            // every point's lower bound of every pair's value (a far pair's: the tracking
            // limit)
            let mut at = vec![vec![track; npts]; np];
            let mut seen: Vec<Option<(f64, Pose)>> = vec![None; np];
            for (k, (_, pose, _)) in self.points.iter().enumerate() {
                let (ra, rb) = &turns_of(self.turns[k]);
                let mut boxes: [Option<Obb>; 23] = [None; 23];
                for (q, &(i, j)) in pairs.iter().enumerate() {
                    if far[q] {
                        continue;
                    }
                    // a full sweep keeps every value below the tracking limit; before the best
                    // point so far, a value equal to the best is taken too (the lowest point wins)
                    let cut = if track_extra > 0.0 {
                        track
                    } else {
                        beating(best[q], k, limit)
                    };
                    if let Some((lb, p0)) = seen[q] {
                        let moved = pair_moved(reach_of[i], reach_of[j], *pose, p0);
                        if lb - moved >= cut {
                            at[q][k] = lb - moved;
                            continue;
                        }
                    }
                    let bi = *boxes[i].get_or_insert_with(|| solids.member_turned(i, ra, rb));
                    let bj = *boxes[j].get_or_insert_with(|| solids.member_turned(j, ra, rb));
                    let (Ok(v) | Err(v)) = crate::geometry::signed_distance_or_bound(&bi, &bj, cut)
                        .inspect(|&c| keep_least(&mut best[q], c, k));
                    seen[q] = Some((v, *pose));
                    at[q][k] = v;
                }
            }
            at
        };
        let mut out = Vec::with_capacity(np);
        for (q, &p) in pairs.iter().enumerate() {
            let (c, k) = best[q];
            if !c.is_finite() {
                // never below the limit at any sample: above the threshold everywhere
                let (_, pose, _) = self.points[0];
                out.push(PairMinimum {
                    pair: p,
                    clearance: if clear_values {
                        solids.pair_clearance(p, pose)
                    } else {
                        f64::INFINITY
                    },
                    pose,
                    refined: false,
                });
                continue;
            }
            if c >= limit {
                out.push(PairMinimum {
                    pair: p,
                    clearance: c,
                    pose: self.points[k].1,
                    refined: false,
                });
                continue;
            }
            // a poll needs its value only where it beats the best so far (`cut`)
            let f = |u: [f64; 2], cut: f64| {
                let turns = Solids::rotations(self.space.pose(self.space.project(u)));
                solids
                    .pair_clearance_turned(p, &turns, cut)
                    .unwrap_or(f64::INFINITY)
            };
            // a search may stop once what is left to find at its step (reach * step, both
            // members moving) cannot bring the pair below the threshold
            let rate = 2.0 * reach * 1.2;
            // a minimum on the boundary is searched along it; one inside, by the compass,
            // whose polls beyond the boundary are projected onto it
            let (cb, ub) = match self.points[k].2 {
                Some(t) => {
                    let mut g = |t: f64, cut: f64| {
                        let turns = match rim.as_deref_mut() {
                            Some(rim) => rim.get(t, &self.space),
                            None => rim_turns(&self.space, t),
                        };
                        solids
                            .pair_clearance_turned(p, &turns, cut)
                            .unwrap_or(f64::INFINITY)
                    };
                    let (cb, tb) = self.along_boundary(&mut g, t, c, threshold, rate);
                    (cb, self.space.boundary(tb))
                }
                None => self.interior(&f, self.points[k].0, c, threshold, rate),
            };
            out.push(PairMinimum {
                pair: p,
                clearance: cb,
                pose: self.space.pose(self.space.project(ub)),
                refined: true,
            });
        }
        Sweep { minima: out, at }
    }

    /// The sweep of pairs that all have priors ([`Self::search_pairs`] with `prior` given),
    /// pair by pair. A point whose prior bound is at least the refinement limit is skipped
    /// whatever the pair has found so far (the cut never exceeds the limit), so only the
    /// others are visited, in increasing order as in the point-major sweep; a pair's state
    /// depends on its own points alone, so the values and minima are those of that sweep,
    /// bit for bit, at a fraction of its loop. Each pair is first taken where its bounds are
    /// least (where the design swept before had its minimum): the value there is near the
    /// pair's least, so the cut falls at once and the bounds skip more of the other points.
    /// The minimum and its point are the plain sweep's: a tie at a lower point still wins.
    #[allow(clippy::too_many_arguments)]
    fn sweep_with_priors(
        &self,
        solids: &Solids,
        pairs: &[(usize, usize)],
        prior: &[Option<Prior>],
        limit: f64,
        reach_of: &[(usize, f64)],
        best: &mut [(f64, usize)],
    ) -> Vec<Vec<f64>> {
        let npts = self.points.len();
        let mut at = Vec::with_capacity(pairs.len());
        let mut open: Vec<usize> = Vec::with_capacity(npts);
        for (q, &(i, j)) in pairs.iter().enumerate() {
            let pr = prior[q]
                .as_ref()
                .expect("a sweep with priors has one for every pair");
            open.clear();
            // The bounds ([`Prior`]), in loops without branches (this sweep's many pairs
            // spend much of their time here), then the first least of them, as `min_by`
            // finds it, then the row's values: the bounds less the rounding allowance (each
            // pair's row written once, in place: it becomes the pair's trace).
            let mut row: Vec<f64> = Vec::with_capacity(npts);
            let (full, s) = pr.full;
            match pr.own {
                None => row.extend(full.iter().map(|f| f - s)),
                Some((own, so)) => {
                    row.extend(full.iter().zip(own).map(|(f, o)| (f - s).max(o - so)))
                }
            }
            let mut first = (0, f64::NAN);
            for (k, &b) in row.iter().enumerate() {
                if k == 0 || b.total_cmp(&first.1).is_lt() {
                    first = (k, b);
                }
            }
            for (k, v) in row.iter_mut().enumerate() {
                *v -= SHIFT_EPS;
                if *v < limit {
                    open.push(k);
                }
            }
            let k0 = first.0;
            let (ra, rb) = &turns_of(self.turns[k0]);
            let (bi, bj) = (
                solids.member_turned(i, ra, rb),
                solids.member_turned(j, ra, rb),
            );
            let (Ok(v) | Err(v)) = crate::geometry::signed_distance_or_bound(&bi, &bj, limit)
                .inspect(|&c| best[q] = (c, k0));
            let mut seen = (v, self.points[k0].1);
            row[k0] = v;
            for &k in &open {
                if k == k0 {
                    continue;
                }
                let pose = self.points[k].1;
                let cut = beating(best[q], k, limit);
                // another design's bound here (set above), less what the pair can differ
                if row[k] >= cut {
                    continue;
                }
                let (lb, p0) = seen;
                let moved = pair_moved(reach_of[i], reach_of[j], pose, p0);
                if lb - moved >= cut {
                    row[k] = lb - moved;
                    continue;
                }
                let (ra, rb) = &turns_of(self.turns[k]);
                let (bi, bj) = (
                    solids.member_turned(i, ra, rb),
                    solids.member_turned(j, ra, rb),
                );
                let (Ok(v) | Err(v)) = crate::geometry::signed_distance_or_bound(&bi, &bj, cut)
                    .inspect(|&c| keep_least(&mut best[q], c, k));
                seen = (v, pose);
                row[k] = v;
            }
            at.push(row);
        }
        at
    }

    /// The least clearance over the rule pairs at one pose, and the pair (for maps).
    pub fn least_at(&self, solids: &Solids, pose: Pose) -> (f64, (usize, usize)) {
        let boxes = solids.at(pose);
        let mut best = (f64::INFINITY, self.pairs[0]);
        for &(i, j) in &self.pairs {
            if let Some(c) = below(&boxes[i], &boxes[j], best.0) {
                best = (c, (i, j));
            }
        }
        best
    }

    /// Compass search inside the workspace from `u` (value `c`), until the step is spent or
    /// `c - rate * step >= stop` (nothing below `stop` left within reach of the step).
    fn interior(
        &self,
        f: &dyn Fn([f64; 2], f64) -> f64,
        mut u: [f64; 2],
        mut c: f64,
        stop: f64,
        rate: f64,
    ) -> (f64, [f64; 2]) {
        let mut h = self.step;
        for _ in 0..=SHRINKS {
            for _ in 0..MOVES {
                let mut next: Option<(f64, [f64; 2])> = None;
                for d in COMPASS_DIRS {
                    let v = self.space.project([u[0] + h[0] * d[0], u[1] + h[1] * d[1]]);
                    if v == u {
                        continue;
                    }
                    let cv = f(v, next.map_or(c, |(cb, _)| cb.min(c)));
                    if cv < c && next.is_none_or(|(cb, _)| cv < cb) {
                        next = Some((cv, v));
                    }
                }
                match next {
                    Some((cv, v)) => (c, u) = (cv, v),
                    None => break,
                }
            }
            if c - rate * h[0].hypot(h[1]) >= stop {
                break;
            }
            h = [h[0] / 2.0, h[1] / 2.0];
        }
        (c, u)
    }

    /// Compass search along the boundary from parameter `t`, stopping as [`Self::interior`];
    /// `f(t, cut)` is the pair's value at boundary parameter `t`. Returns the least value and
    /// its parameter.
    fn along_boundary(
        &self,
        f: &mut dyn FnMut(f64, f64) -> f64,
        mut t: f64,
        mut c: f64,
        stop: f64,
        rate: f64,
    ) -> (f64, f64) {
        let mut dt = RIM_STEP_DEG / 360.0;
        // the boundary's length per unit of its parameter, bounding a move of dt
        let per_t = {
            let (a, b) = (self.space.boundary(0.0), self.space.boundary(1e-3));
            (a[0] - b[0]).hypot(a[1] - b[1]) / 1e-3 * 1.5
        };
        for _ in 0..=SHRINKS {
            if c - rate * per_t * dt >= stop {
                break;
            }
            for _ in 0..MOVES {
                // (infinity stands for "not below c")
                let a = f(t + dt, c);
                let b = f(t - dt, c);
                if a < c && a <= b {
                    (c, t) = (a, t + dt);
                } else if b < c {
                    (c, t) = (b, t - dt);
                } else {
                    break;
                }
            }
            dt /= 2.0;
        }
        (c, t)
    }
}

/// The value below which a pair's value at sweep point `k` is worth computing: below its
/// best so far `best` = (value, point), where a tie at a lower point wins too, and at most
/// the refinement limit.
fn beating(best: (f64, usize), k: usize, limit: f64) -> f64 {
    if k < best.1 {
        best.0.next_up().min(limit)
    } else {
        best.0.min(limit)
    }
}

/// `best` = (value, point) becomes (`c`, `k`) where `c` is lower, or equal at a lower point.
fn keep_least(best: &mut (f64, usize), c: f64, k: usize) {
    if c < best.0 || (c == best.0 && k < best.1) {
        *best = (c, k)
    }
}

/// How far a pair can have come closer between poses `was` and `now`: each member, given
/// as (the angle it follows, its reach) by [`Solids::member_reach`], moves by at most its
/// reach times that angle's change.
fn pair_moved((ai, ri): (usize, f64), (aj, rj): (usize, f64), now: Pose, was: Pose) -> f64 {
    let (angle, was) = ([now.theta1, now.theta2], [was.theta1, was.theta2]);
    ri * (angle[ai] - was[ai]).abs() + rj * (angle[aj] - was[aj]).abs()
}

/// The signed distance of two boxes if it is below `cut`, found cheaply where it is not: the
/// bounding spheres, then the separating-axis gap, bound it from below.
fn below(a: &Obb, b: &Obb, cut: f64) -> Option<f64> {
    signed_distance_below(a, b, cut)
}

/// The least of a set of pair minima (`None` if empty).
pub fn least(pairs: &[PairMinimum]) -> Option<PairMinimum> {
    pairs
        .iter()
        .copied()
        .min_by(|a, b| a.clearance.total_cmp(&b.clearance))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Self-consistency: the rim table's rotations are those computed from the pose, bit for
    /// bit, on a hit and on a miss, for the disk and the box workspace.
    #[test]
    fn rim_table_gives_the_computed_rotations() {
        let disk = Space::of(&Workspace::default_cone());
        let rect = Space::Rect {
            lo: [-0.4, -0.3],
            hi: [0.35, 0.3],
            n: [3, 3],
        };
        for space in [disk, rect] {
            let mut table = RimTurns::default();
            for k in 0..50 {
                let t = k as f64 / 37.0 + 1e-3;
                for _ in 0..2 {
                    let (a, b) = table.get(t, &space);
                    let (ra, rb) = rim_turns(&space, t);
                    for (x, y) in a.iter().chain(b.iter()).zip(ra.iter().chain(rb.iter())) {
                        assert_eq!(x.to_bits(), y.to_bits(), "t {t}");
                    }
                }
            }
        }
    }

    /// Self-consistency: the sweep points' table of sines and cosines gives the rotations
    /// `Solids::rotations` computes at each point, bit for bit.
    #[test]
    fn sweep_point_table_gives_the_computed_rotations() {
        let search = ClearanceSearch::new(&Workspace::default_cone());
        assert_eq!(search.turns.len(), search.points.len());
        for (t, (_, pose, _)) in search.turns.iter().zip(&search.points) {
            let (a, b) = turns_of(*t);
            let (ra, rb) = Solids::rotations(*pose);
            for (x, y) in a.iter().chain(b.iter()).zip(ra.iter().chain(rb.iter())) {
                assert_eq!(x.to_bits(), y.to_bits(), "{pose:?}");
            }
        }
    }
}
