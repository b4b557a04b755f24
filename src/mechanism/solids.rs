//! The members of `seed-2015` as solids, and which pairs of them must keep clear
//! (docs/model.md Sect. 7).
//!
//! Every beam element is the box of its section between its two nodes, oriented as the FE
//! model orients it (width along the element's width direction, height normal to it), placed
//! at the pose with its component: A's members turn by `Rx(theta1)`, B's by `Ry(theta2)`, and
//! a driven link moves with its joint point `B_i` (it stays parallel to z). The sub-plates have
//! no solid in the model and are not checked.
//!
//! Candidate pairs are the members of different components (A, B and each of the four
//! links). A pair joined at a joint (a link's lower element and the member of A or B that ends
//! at its `B_i`) is not checked at all: the stick model has no geometry of the pin and its
//! fork, which is where those two meet; every other pair is checked everywhere along both
//! members. Of the candidates, the pairs that the Table 1 design keeps clear over its whole
//! workspace are the **rules**; the pairs that overlap even for Table 1 ([`ARTIFACTS`]) are
//! artifacts of the reconstruction's unknown real shapes (a stick model whose sections were
//! chosen for stiffness, not a solid layout) and are reported, never constrained.

use nalgebra::{Matrix3, Vector3};

use super::Design;
use crate::geometry::Obb;
use crate::kinematics::{rx, ry, Pose};

/// Which rigid body a member moves with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    A,
    B,
    /// Driven link 1..4.
    Link(u8),
}

/// Member names (the paper's node numbers; link elements by link and half), in the order of
/// [`Solids::at`].
pub const MEMBERS: [&str; 23] = [
    "A arm 11-12",
    "A base 12-13",
    "A base 13-14",
    "A arm 14-15",
    "A post 13-16",
    "A crossbar 16-17",
    "A crossbar 16-18",
    "B short side 21-22",
    "B long side 22-23",
    "B long side 23-24",
    "B short side 24-25",
    "B short side 25-26",
    "B long side 26-27",
    "B long side 27-28",
    "B short side 28-21",
    "link 1 lower",
    "link 1 upper",
    "link 2 lower",
    "link 2 upper",
    "link 3 lower",
    "link 3 upper",
    "link 4 lower",
    "link 4 upper",
];

/// The component of member `m`.
pub fn component(m: usize) -> Component {
    match m {
        0..=6 => Component::A,
        7..=14 => Component::B,
        _ => Component::Link(((m - 15) / 2 + 1) as u8),
    }
}

/// Pairs joined at a joint, as (link's lower element, member ending at its B_i): B1 = node 17,
/// B3 = node 18 (A's crossbar ends), B2 = node 23, B4 = node 27 (the middle of B's long sides).
const JOINED: [(usize, usize); 6] = [(15, 5), (19, 6), (17, 8), (17, 9), (21, 12), (21, 13)];

/// The candidate pairs `(i, j)`, `i < j`: members of different components not joined at a
/// joint.
pub fn candidate_pairs() -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for i in 0..MEMBERS.len() {
        for j in i + 1..MEMBERS.len() {
            let joined = JOINED
                .iter()
                .any(|&(a, b)| (a, b) == (i, j) || (b, a) == (i, j));
            if component(i) != component(j) && !joined {
                out.push((i, j));
            }
        }
    }
    out
}

/// The candidate pairs that overlap for the Table 1 design somewhere in its 30-degree cone
/// (`tests/clearance.rs` derives this list again from Table 1): A's arms (70 mm deep along x
/// at x_A = r2 + c_A) reach into B's long sides at x = r2 (7 mm at home, 23.8 mm at the rim),
/// and into links 2 and 4 when B tilts (20 mm). docs/model.md Sect. 7 gives the reasons.
pub const ARTIFACTS: [(&str, &str); 6] = [
    ("A arm 11-12", "B long side 26-27"),
    ("A arm 11-12", "B long side 27-28"),
    ("A arm 11-12", "link 4 lower"),
    ("A arm 14-15", "B long side 22-23"),
    ("A arm 14-15", "B long side 23-24"),
    ("A arm 14-15", "link 2 lower"),
];

fn index(name: &str) -> usize {
    MEMBERS
        .iter()
        .position(|m| *m == name)
        .expect("a member name")
}

/// The rule pairs: every candidate pair but the [`ARTIFACTS`].
pub fn rule_pairs() -> Vec<(usize, usize)> {
    let art: Vec<(usize, usize)> = ARTIFACTS
        .iter()
        .map(|(a, b)| {
            let (i, j) = (index(a), index(b));
            (i.min(j), i.max(j))
        })
        .collect();
    candidate_pairs()
        .into_iter()
        .filter(|p| !art.contains(p))
        .collect()
}

/// The artifact pairs as member indices.
pub fn artifact_pairs() -> Vec<(usize, usize)> {
    candidate_pairs()
        .into_iter()
        .filter(|p| !rule_pairs().contains(p))
        .collect()
}

/// A pair's name, "member / member".
pub fn pair_name(p: (usize, usize)) -> String {
    format!("{} / {}", MEMBERS[p.0], MEMBERS[p.1])
}

/// The mechanism's two mirror symmetries (every design is symmetric: one section per group):
/// `y -> -y` maps the members so with `theta1 -> -theta1`, `x -> -x` with `theta2 -> -theta2`.
/// Index `[0]` is the y mirror, `[1]` the x mirror.
const MIRROR: [[usize; 23]; 2] = [
    [
        0, 1, 2, 3, 4, 6, 5, // A: the crossbar halves swap
        10, 9, 8, 7, 14, 13, 12, 11, // B: 21<->25, 22<->24, 26<->28
        19, 20, 17, 18, 15, 16, 21, 22, // links 1 <-> 3
    ],
    [
        3, 2, 1, 0, 4, 5, 6, // A: 11<->15, 12<->14
        14, 13, 12, 11, 10, 9, 8, 7, // B: 22<->28, 23<->27, 24<->26
        15, 16, 21, 22, 19, 20, 17, 18, // links 2 <-> 4
    ],
];

/// A pair mirrored by `MIRROR[k]`, as `(low, high)`.
pub fn mirror_pair(p: (usize, usize), k: usize) -> (usize, usize) {
    let (a, b) = (MIRROR[k][p.0], MIRROR[k][p.1]);
    (a.min(b), a.max(b))
}

/// A pose mirrored with `MIRROR[k]`.
pub fn mirror_pose(pose: Pose, k: usize) -> Pose {
    if k == 0 {
        Pose::new(-pose.theta1, pose.theta2)
    } else {
        Pose::new(pose.theta1, -pose.theta2)
    }
}

/// The images of a pair and a pose under the symmetry group (identity, y, x, both mirrors).
pub fn orbit(p: (usize, usize), pose: Pose) -> [((usize, usize), Pose); 4] {
    let y = (mirror_pair(p, 0), mirror_pose(pose, 0));
    let x = (mirror_pair(p, 1), mirror_pose(pose, 1));
    let xy = (mirror_pair(y.0, 1), mirror_pose(y.1, 1));
    [(p, pose), y, x, xy]
}

/// A design's home nodes of A and B and its joint points B_i (links 1..4).
struct Nodes {
    a: [Vector3<f64>; 8],
    b: [Vector3<f64>; 8],
    joints: [Vector3<f64>; 4],
}

impl Nodes {
    fn of(d: &Design) -> Self {
        let a = super::home_nodes_a(d).map(|n| n.1);
        let b = super::home_nodes_b(d).map(|n| n.1);
        Nodes {
            a,
            b,
            joints: [a[6], b[2], a[7], b[6]],
        }
    }
}

/// The members of one design at the home pose, in their components' frames.
#[derive(Clone, Debug)]
pub struct Solids {
    home: [Obb; 23],
    /// Joint points B_i at home (links 1..4).
    b_home: [Vector3<f64>; 4],
}

impl Solids {
    pub fn new(d: &Design) -> Self {
        let nodes = Nodes::of(d);
        // (a loop, not 23 calls laid out one after another: less code to fetch, see below)
        let mut home = [Obb::EMPTY; 23];
        for (m, h) in home.iter_mut().enumerate() {
            *h = Self::member_home(d, m, &nodes);
        }
        Solids {
            home,
            b_home: nodes.joints,
        }
    }

    /// Member `m`'s box at home: the element of mechanism::build, same order. (Not inlined:
    /// each test builds one design's solids right after the model's solves have taken the
    /// caches, and one copy of this is 23 times less code to fetch than one per member.)
    #[inline(never)]
    fn member_home(d: &Design, m: usize, nodes: &Nodes) -> Obb {
        let prism = |p: Vector3<f64>, q: Vector3<f64>, s: crate::fe::Rect, w: Vector3<f64>| {
            Obb::prism(p, q, s.w, s.h, w)
        };
        let b_home = &nodes.joints;
        match component(m) {
            Component::A => {
                let a = &nodes.a;
                let (i, j, s, w) = super::beams_a(d)[m];
                prism(a[i], a[j], s, w)
            }
            Component::B => {
                let b = &nodes.b;
                let k = m - 7;
                let (s, w) = super::section_b(d, k);
                prism(b[k], b[(k + 1) % 8], s, w)
            }
            Component::Link(i) => {
                let i = (i - 1) as usize;
                let bi = b_home[i];
                let w = if i % 2 == 0 {
                    Vector3::y()
                } else {
                    Vector3::x()
                };
                let top = bi + Vector3::z() * d.l_ab;
                let mid = (bi + top) * 0.5;
                if (m - 15) % 2 == 0 {
                    prism(bi, mid, d.link, w)
                } else {
                    prism(mid, top, d.link, w)
                }
            }
        }
    }

    /// These solids with the members `ms` (and the joint points of the links among them) of
    /// design `d` instead: for those members the same as `Solids::new(d)`, at the cost of
    /// those alone.
    pub fn with_members_of(&self, d: &Design, ms: &[usize]) -> Solids {
        let mut s = self.clone();
        s.set_members_of(d, ms);
        s
    }

    /// In place, [`Self::with_members_of`]: the members `ms` (and the links' joint points) of
    /// design `d` (a scratch copy reused over many designs costs no copy of the others).
    pub fn set_members_of(&mut self, d: &Design, ms: &[usize]) {
        let nodes = Nodes::of(d);
        for &m in ms {
            if let Component::Link(i) = component(m) {
                self.b_home[(i - 1) as usize] = nodes.joints[(i - 1) as usize];
            }
            self.home[m] = Self::member_home(d, m, &nodes);
        }
    }

    /// Members `ms` (and the links' joint points) as they are in `other`.
    pub fn copy_members_from(&mut self, other: &Solids, ms: &[usize]) {
        for &m in ms {
            if let Component::Link(i) = component(m) {
                self.b_home[(i - 1) as usize] = other.b_home[(i - 1) as usize];
            }
            self.home[m] = other.home[m];
        }
    }

    /// Every member at the home pose, in its component's frame.
    pub fn home(&self) -> &[Obb; 23] {
        &self.home
    }

    /// Whether member `m` (a link) hangs from a joint point that differs from `other`'s
    /// (a link's motion at a pose follows its `B_i`).
    pub fn joint_moved(&self, other: &Solids, m: usize) -> bool {
        match component(m) {
            Component::Link(i) => self.b_home[(i - 1) as usize] != other.b_home[(i - 1) as usize],
            _ => false,
        }
    }

    /// How far any point of member `m` can be from where it is in `other` at a pose whose
    /// angles are at most `tilt` = (|theta1|, |theta2|) [m]: a bound on the Hausdorff
    /// distance of the member's two boxes there, so that a pair's clearance differs between
    /// the two designs by at most the sum of its members' bounds. A and B turn their members
    /// rigidly (the rotation keeps the home boxes' vertex shift, [`Obb::vertex_shift`]); a
    /// link is shifted besides by `(R - I)` times its joint point's change, and
    /// `|(R - I) u| <= |angle| |u|`. `mine` and `theirs` are the member's home box's
    /// [`Obb::vertices`] in `self` and in `other` (a caller comparing one design with several
    /// keeps them).
    pub fn member_shift(
        &self,
        other: &Solids,
        m: usize,
        tilt: [f64; 2],
        mine: &[Vector3<f64>; 8],
        theirs: &[Vector3<f64>; 8],
    ) -> f64 {
        let shift = crate::geometry::vertex_shift_of(mine, theirs);
        match component(m) {
            Component::Link(i) => {
                let i = (i - 1) as usize;
                shift + tilt[i % 2] * (self.b_home[i] - other.b_home[i]).norm()
            }
            _ => shift,
        }
    }

    /// Every member at `pose`, in the order of [`MEMBERS`].
    pub fn at(&self, pose: Pose) -> [Obb; 23] {
        let (ra, rb) = (rx(pose.theta1), ry(pose.theta2));
        std::array::from_fn(|m| self.member_turned(m, &ra, &rb))
    }

    /// Member `m` alone at `pose`.
    pub fn member_at(&self, m: usize, pose: Pose) -> Obb {
        let (ra, rb) = Self::rotations(pose);
        self.member_turned(m, &ra, &rb)
    }

    /// The rotations of A (about x by theta1) and B (about y by theta2) at `pose`.
    pub fn rotations(pose: Pose) -> (Matrix3<f64>, Matrix3<f64>) {
        (rx(pose.theta1), ry(pose.theta2))
    }

    /// Member `m` with A and B turned by `ra` (about x) and `rb` (about y), as
    /// [`Solids::rotations`] builds them: [`Obb::moved`] by its component's rotation (a link
    /// shifted by its joint point's move), with the rotations' products by their ones and
    /// zeros left out (the sweeps' innermost loops place boxes; the same values up to a
    /// zero's sign).
    #[inline]
    pub fn member_turned(&self, m: usize, ra: &Matrix3<f64>, rb: &Matrix3<f64>) -> Obb {
        let home = &self.home[m];
        match component(m) {
            Component::A => home.turned_about_x(ra),
            Component::B => home.turned_about_y(rb),
            Component::Link(i) => {
                let i = (i - 1) as usize;
                let b = &self.b_home[i];
                // (the joint point turned with its component, then the link shifted by its move)
                let turned = if i % 2 == 0 {
                    crate::geometry::turn_about_x(ra, b)
                } else {
                    crate::geometry::turn_about_y(rb, b)
                };
                home.shifted(&(turned - b))
            }
        }
    }

    /// How member `m` moves with the pose: the angle it follows (0: theta1, 1: theta2; a
    /// link translates with its joint point on A or B) and the largest distance of its points
    /// from that angle's axis, so that the member moves by at most that times the angle's
    /// change. [`Solids::reach`] is the largest over the members.
    #[inline(never)] // (one copy for the loops over the members: see `member_home`)
    pub fn member_reach(&self, m: usize) -> (usize, f64) {
        match component(m) {
            Component::Link(i) => {
                let i = (i - 1) as usize;
                (i % 2, self.b_home[i].norm())
            }
            c => {
                let axis = if matches!(c, Component::A) { 0 } else { 1 };
                let b = &self.home[m];
                let off: f64 = b
                    .centre
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| *k != axis)
                    .map(|(_, c)| c * c)
                    .sum::<f64>()
                    .sqrt();
                (axis, off + b.radius())
            }
        }
    }

    /// The signed clearance of pair `p` at `pose` [m] (`geometry::signed_distance`).
    pub fn pair_clearance(&self, p: (usize, usize), pose: Pose) -> f64 {
        self.pair_clearance_turned(p, &Self::rotations(pose), f64::INFINITY)
            .expect("below infinity")
    }

    /// [`Solids::pair_clearance`] at the pose of the rotations `turns`
    /// ([`Solids::rotations`]) if it is below `cut` (found cheaply where it is not).
    pub fn pair_clearance_turned(
        &self,
        p: (usize, usize),
        turns: &(Matrix3<f64>, Matrix3<f64>),
        cut: f64,
    ) -> Option<f64> {
        let (ra, rb) = turns;
        crate::geometry::signed_distance_below(
            &self.member_turned(p.0, ra, rb),
            &self.member_turned(p.1, ra, rb),
            cut,
        )
    }

    /// The largest distance any point of a member can have from the axis it turns about
    /// (for A: x, for B: y; a link moves like its joint point), bounding how fast a
    /// clearance can change with the pose: `|d clearance| <= reach * |d theta|` per angle.
    pub fn reach(&self) -> f64 {
        (0..self.home.len())
            .map(|m| self.member_reach(m).1)
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanism::{build, ModelSpec};

    /// Self-consistency: the solids are the FE model's elements (end nodes, width direction,
    /// section) at random poses, so the clearance sees the model the frequencies come from.
    #[test]
    fn solids_are_the_fe_elements_at_every_pose() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let d = Design::default();
        let s = Solids::new(&d);
        for _ in 0..20 {
            let pose = Pose::new(rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5));
            let m = build(&d, pose, ModelSpec::euler_bernoulli(1)).unwrap();
            let boxes = s.at(pose);
            assert_eq!(m.frame.beams.len(), 23);
            for (k, beam) in m.frame.beams.iter().enumerate() {
                let e = Obb::prism(
                    m.frame.nodes[beam.n1],
                    m.frame.nodes[beam.n2],
                    beam.section.w,
                    beam.section.h,
                    beam.width_dir,
                );
                let b = &boxes[k];
                assert!((e.centre - b.centre).norm() < 1e-12, "{}", MEMBERS[k]);
                assert!((e.half - b.half).norm() < 1e-12, "{}", MEMBERS[k]);
                for c in 0..3 {
                    // an axis or its opposite: the box is the same
                    let dot = e.axes.column(c).dot(&b.axes.column(c)).abs();
                    assert!((dot - 1.0).abs() < 1e-12, "{} axis {c}", MEMBERS[k]);
                }
            }
        }
    }

    /// docs/model.md Sect. 7: at home A's crossbar stands r2 - (a_cross.w + b_long.w) / 2 =
    /// 26.5 mm from B's long sides (the crossbar's faces at x = +-a_cross.w/2, the sides'
    /// inner faces at x = +-(r2 - b_long.w/2)).
    #[test]
    fn table1_home_crossbar_to_ring_sides_is_26_5_mm() {
        let d = Design::default();
        let s = Solids::new(&d);
        let expect = d.r2 - (d.a_cross.w + d.b_long.w) / 2.0;
        assert!((expect - 0.0265).abs() < 1e-12);
        for cross in [5, 6] {
            for side in [8, 9, 12, 13] {
                let c = s.pair_clearance((cross, side), Pose::new(0.0, 0.0));
                assert!(
                    (c - expect).abs() < 1e-12,
                    "{}: {c}",
                    pair_name((cross, side))
                );
            }
        }
    }

    /// The mirrors map the mechanism into itself: every candidate pair's clearance at a pose
    /// equals its mirror image's at the mirrored pose (a design with unequal sections per
    /// group cannot be expressed, so every design is symmetric).
    #[test]
    fn mirrored_pairs_at_mirrored_poses_are_equally_clear() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut d = Design::default();
        d.set("a_cross.w", 0.066).unwrap();
        d.set("r1", 0.07).unwrap();
        let s = Solids::new(&d);
        let pairs = candidate_pairs();
        for _ in 0..30 {
            let pose = Pose::new(rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5));
            for &p in &pairs {
                let c = s.pair_clearance(p, pose);
                for (q, qp) in orbit(p, pose) {
                    assert!(pairs.contains(&q), "{} -> {}", pair_name(p), pair_name(q));
                    let cq = s.pair_clearance(q, qp);
                    assert!(
                        (c - cq).abs() < 1e-12,
                        "{} {c} vs {} {cq}",
                        pair_name(p),
                        pair_name(q)
                    );
                }
            }
        }
        // the group is a group: each mirror is an involution
        for k in 0..2 {
            for m in 0..23 {
                assert_eq!(MIRROR[k][MIRROR[k][m]], m);
                let same_kind = matches!(
                    (component(m), component(MIRROR[k][m])),
                    (Component::A, Component::A)
                        | (Component::B, Component::B)
                        | (Component::Link(_), Component::Link(_))
                );
                assert!(same_kind, "{}", MEMBERS[m]);
            }
        }
    }

    #[test]
    fn pairs_partition_the_candidates() {
        let c = candidate_pairs();
        let r = rule_pairs();
        let a = artifact_pairs();
        assert_eq!(r.len() + a.len(), c.len());
        assert_eq!(a.len(), ARTIFACTS.len());
        // no pair within one component, none joined
        assert!(c.iter().all(|&(i, j)| component(i) != component(j)));
        assert!(!c.contains(&(5, 15)) && !c.contains(&(8, 17)));
    }
}
