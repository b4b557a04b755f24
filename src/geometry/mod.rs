//! Clearance of solid members: oriented boxes, their distance and their penetration depth.
//! General geometry: knows nothing of the mechanism (`mechanism::solids` places its members).
//!
//! The signed distance of two boxes is their Euclidean distance where they are apart, and
//! minus their penetration depth where they overlap (the shortest translation that separates
//! them). Both are exact:
//!
//! - **Overlap** is decided by the separating-axis test on the 15 candidate axes of two boxes
//!   (3 face normals each, 9 edge cross products; Gottschalk, Lin & Manocha, "OBBTree", 1996).
//!   The penetration depth of two convex polyhedra is attained along a face normal of their
//!   Minkowski difference, whose normals are exactly those 15 directions, so the least
//!   overlap over them is the depth.
//! - **Distance** of separated boxes: the closest pair of points lies on a vertex of one box
//!   and anywhere on the other, or on two edges (a face-to-face or edge-to-face closest pair
//!   is always also realised at an edge endpoint or an edge crossing). So the distance is the
//!   least of the 16 vertex-to-box distances and the 144 edge-to-edge distances.

use nalgebra::{Matrix3, Vector3};

/// An oriented box: centre, orthonormal axes (the columns of `axes`) and half extents along
/// them [m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obb {
    pub centre: Vector3<f64>,
    pub axes: Matrix3<f64>,
    pub half: Vector3<f64>,
}

impl Obb {
    /// A placeholder to fill an array before its boxes are built: a point at the origin
    /// (zero axes and extents).
    pub(crate) const EMPTY: Obb = Obb {
        centre: Vector3::new(0.0, 0.0, 0.0),
        axes: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        half: Vector3::new(0.0, 0.0, 0.0),
    };

    /// The box of a prism of section `width x height` between `p1` and `p2`, its width along
    /// `width_dir` (made normal to the axis), its height along `axis x width`.
    pub fn prism(
        p1: Vector3<f64>,
        p2: Vector3<f64>,
        width: f64,
        height: f64,
        width_dir: Vector3<f64>,
    ) -> Self {
        let along = p2 - p1;
        let len = along.norm();
        let e1 = along / len;
        let w = (width_dir - e1 * e1.dot(&width_dir)).normalize();
        let h = e1.cross(&w);
        Obb {
            centre: (p1 + p2) * 0.5,
            axes: Matrix3::from_columns(&[e1, w, h]),
            half: Vector3::new(0.5 * len, 0.5 * width, 0.5 * height),
        }
    }

    /// The box moved rigidly: rotated by `r` about the origin, then shifted by `t`.
    // (inlined wherever it is called: the sweeps place boxes in their innermost loops, and
    // left to the partitioning of codegen units it was once a call, 10 % of a sweep)
    #[inline]
    pub fn moved(&self, r: &Matrix3<f64>, t: &Vector3<f64>) -> Self {
        Obb {
            centre: r * self.centre + t,
            axes: r * self.axes,
            half: self.half,
        }
    }

    /// The box turned about the x axis through the origin by `r` (a rotation with `r[0][0] =
    /// 1` and zeros in the rest of its first row and column, as `kinematics::rx` builds it):
    /// [`Obb::moved`] by `r` without the products by that row's and column's ones and zeros
    /// (16 products where the full ones take 36), the same values up to a zero's sign.
    #[inline]
    pub fn turned_about_x(&self, r: &Matrix3<f64>) -> Self {
        self.turned_by(|v| turn_about_x(r, &v))
    }

    /// [`Obb::turned_about_x`] about the y axis (`r[1][1] = 1`, as `kinematics::ry` builds
    /// it).
    #[inline]
    pub fn turned_about_y(&self, r: &Matrix3<f64>) -> Self {
        self.turned_by(|v| turn_about_y(r, &v))
    }

    #[inline]
    fn turned_by(&self, turn: impl Fn(Vector3<f64>) -> Vector3<f64>) -> Self {
        let a = &self.axes;
        Obb {
            centre: turn(self.centre),
            axes: Matrix3::from_columns(&[
                turn(a.column(0).into_owned()),
                turn(a.column(1).into_owned()),
                turn(a.column(2).into_owned()),
            ]),
            half: self.half,
        }
    }

    /// The box shifted by `t` (turned by no rotation).
    #[inline]
    pub fn shifted(&self, t: &Vector3<f64>) -> Self {
        Obb {
            centre: self.centre + t,
            ..*self
        }
    }

    /// Radius of the sphere about the centre that holds the box.
    pub fn radius(&self) -> f64 {
        self.half.norm()
    }

    /// A bound on the Hausdorff distance between this box and `other`: the largest distance
    /// between corresponding vertices. Every point of one box is a convex combination of its
    /// vertices; the same combination of the other's vertices lies in the other box and is no
    /// farther away than the largest vertex move. A signed distance (distance or minus
    /// penetration depth) changes by at most this when one box is replaced by the other.
    pub fn vertex_shift(&self, other: &Obb) -> f64 {
        vertex_shift_of(&self.vertices(), &other.vertices())
    }

    /// The eight vertices, vertex `k` at `centre + sum_i s_i half_i axis_i` with `s_i = +1`
    /// where bit `i` of `k` is set, else -1, summed in the order of `i`.
    pub fn vertices(&self) -> [Vector3<f64>; 8] {
        // (`axis * (-h)` is `-(axis * h)` and `p + (-e)` is `p - e` exactly: the three half
        // edges are scaled once and the vertices built by adding or subtracting them, the
        // same numbers as summing `axis_i * (s_i * half_i)` vertex by vertex)
        let e: [Vector3<f64>; 3] = std::array::from_fn(|i| self.axes.column(i) * self.half[i]);
        let x = [self.centre - e[0], self.centre + e[0]];
        let xy = [x[0] - e[1], x[1] - e[1], x[0] + e[1], x[1] + e[1]];
        std::array::from_fn(|k| {
            if k & 4 != 0 {
                xy[k & 3] + e[2]
            } else {
                xy[k & 3] - e[2]
            }
        })
    }

    /// Distance from a point to the box (0 inside).
    pub fn point_distance(&self, p: &Vector3<f64>) -> f64 {
        let d = p - self.centre;
        let mut s = 0.0;
        for k in 0..3 {
            let t = self.axes.column(k).dot(&d).abs() - self.half[k];
            if t > 0.0 {
                s += t * t;
            }
        }
        s.sqrt()
    }

    /// The point of the box closest to `p` (`p` itself inside).
    fn closest_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let d = p - self.centre;
        let mut q = self.centre;
        for k in 0..3 {
            let ax = self.axes.column(k);
            q += ax * ax.dot(&d).clamp(-self.half[k], self.half[k]);
        }
        q
    }
}

/// Distance between the segments p0-p1 and q0-q1 (Ericson, Real-Time Collision Detection,
/// Sect. 5.1.9).
pub fn segment_distance(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    q0: &Vector3<f64>,
    q1: &Vector3<f64>,
) -> f64 {
    let (p, q) = segment_closest(p0, p1, q0, q1);
    (p - q).norm()
}

/// `r v` for a rotation `r` about x ([`Obb::turned_about_x`]): nalgebra's sums of products,
/// less the products by `r`'s ones and zeros.
#[inline]
pub fn turn_about_x(r: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    debug_assert!(
        r[(0, 0)] == 1.0 && [r[(0, 1)], r[(0, 2)], r[(1, 0)], r[(2, 0)]] == [0.0; 4],
        "a rotation about x"
    );
    Vector3::new(
        v[0],
        r[(1, 1)] * v[1] + r[(1, 2)] * v[2],
        r[(2, 1)] * v[1] + r[(2, 2)] * v[2],
    )
}

/// `r v` for a rotation `r` about y ([`Obb::turned_about_y`]).
#[inline]
pub fn turn_about_y(r: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    debug_assert!(
        r[(1, 1)] == 1.0 && [r[(1, 0)], r[(1, 2)], r[(0, 1)], r[(2, 1)]] == [0.0; 4],
        "a rotation about y"
    );
    Vector3::new(
        r[(0, 0)] * v[0] + r[(0, 2)] * v[2],
        v[1],
        r[(2, 0)] * v[0] + r[(2, 2)] * v[2],
    )
}

/// [`Obb::vertex_shift`] from the two boxes' [`Obb::vertices`] (a caller comparing one box
/// with several keeps its vertices).
pub fn vertex_shift_of(a: &[Vector3<f64>; 8], b: &[Vector3<f64>; 8]) -> f64 {
    // (the largest square, then its root: the root is monotone and correctly rounded, so
    // this is the largest of the eight norms bit for bit, at one root instead of eight)
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm_squared())
        .fold(0.0, f64::max)
        .sqrt()
}

/// The closest points of the segments p0-p1 and q0-q1 (Ericson, Sect. 5.1.9).
fn segment_closest(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    q0: &Vector3<f64>,
    q1: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.dot(&d1);
    let e = d2.dot(&d2);
    let f = d2.dot(&r);
    let eps = 1e-300;
    let (s, t) = if a <= eps && e <= eps {
        (0.0, 0.0)
    } else if a <= eps {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s = if denom > 1e-14 * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    (p0 + d1 * s, q0 + d2 * t)
}

/// The separating-axis test: the least overlap of the boxes' projections over the 15
/// candidate axes (negative: a separating axis exists, and minus the largest gap is a lower
/// bound of the distance), with that axis (unit, from a towards b).
#[cfg(test)]
fn least_overlap(a: &Obb, b: &Obb) -> f64 {
    least_overlap_axis(a, b, f64::INFINITY).0
}

/// [`least_overlap`] with its axis; once the face normals show a gap of at least `enough`,
/// the cross axes are not tried (the gap found is then a lower bound of the distance that is
/// at least `enough`, which is all a caller with a cut at `enough` needs).
fn least_overlap_axis(a: &Obb, b: &Obb, enough: f64) -> (f64, usize) {
    // In a's frame (Gottschalk et al.): r[i][j] = a_i . b_j, t the centres' offset. Each
    // axis's overlap is a few products of these; the cross axes are normalised by
    // |a_i x b_j| = sqrt(1 - r_ij^2).
    let tw = b.centre - a.centre;
    let ac = [a.axes.column(0), a.axes.column(1), a.axes.column(2)];
    let bc = [b.axes.column(0), b.axes.column(1), b.axes.column(2)];
    let mut r = [[0.0; 3]; 3];
    let mut ar = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = ac[i].dot(&bc[j]);
            ar[i][j] = r[i][j].abs();
        }
    }
    let t = [ac[0].dot(&tw), ac[1].dot(&tw), ac[2].dot(&tw)];
    let (ha, hb) = (a.half, b.half);
    // best: (overlap, which axis: 0..3 a's, 3..6 b's, 6.. cross i*3+j)
    let mut best = (f64::INFINITY, 0usize);
    for i in 0..3 {
        let rb = hb[0] * ar[i][0] + hb[1] * ar[i][1] + hb[2] * ar[i][2];
        let o = ha[i] + rb - t[i].abs();
        if o < best.0 {
            best = (o, i);
        }
    }
    for j in 0..3 {
        let ra = ha[0] * ar[0][j] + ha[1] * ar[1][j] + ha[2] * ar[2][j];
        let tj = t[0] * r[0][j] + t[1] * r[1][j] + t[2] * r[2][j];
        let o = ra + hb[j] - tj.abs();
        if o < best.0 {
            best = (o, 3 + j);
        }
    }
    if best.0 > -enough {
        for i in 0..3 {
            let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
            for j in 0..3 {
                let len = (1.0 - r[i][j] * r[i][j]).max(0.0).sqrt();
                if len < 1e-9 {
                    continue; // parallel edges: the face normals already cover this direction
                }
                let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
                let ra = ha[i1] * ar[i2][j] + ha[i2] * ar[i1][j];
                let rb = hb[j1] * ar[i][j2] + hb[j2] * ar[i][j1];
                let tl = t[i2] * r[i1][j] - t[i1] * r[i2][j];
                let o = (ra + rb - tl.abs()) / len;
                if o < best.0 {
                    best = (o, 6 + 3 * i + j);
                }
            }
        }
    }
    best
}

/// The unit direction of candidate axis `k` of [`least_overlap_axis`], from a towards b.
fn axis_direction(a: &Obb, b: &Obb, k: usize) -> Vector3<f64> {
    let n = match k {
        0..=2 => a.axes.column(k).into_owned(),
        3..=5 => b.axes.column(k - 3).into_owned(),
        _ => a
            .axes
            .column((k - 6) / 3)
            .cross(&b.axes.column((k - 6) % 3))
            .normalize(),
    };
    // orient from a towards b
    if n.dot(&(b.centre - a.centre)) < 0.0 {
        -n
    } else {
        n
    }
}

/// The edge directions `(i of a, j of b)` of a cross axis of [`least_overlap_axis`].
fn cross_edges(k: usize) -> Option<(usize, usize)> {
    (k >= 6).then(|| ((k - 6) / 3, (k - 6) % 3))
}

/// For the cross axis `n` of edges `(i, j)` (from a towards b), the support edges along a_i
/// and b_j: the ends of a's edge through its support vertex `sa` along `n`, then of b's
/// through `sb` along `-n`.
fn support_edges(
    a: &Obb,
    b: &Obb,
    n: &Vector3<f64>,
    (i, j): (usize, usize),
    sa: &Vector3<f64>,
    sb: &Vector3<f64>,
) -> [Vector3<f64>; 4] {
    let (ea, eb) = (a.axes.column(i) * a.half[i], b.axes.column(j) * b.half[j]);
    let (ca, cb) = (sa - ea * sa_sign(a, i, n), sb - eb * sa_sign(b, j, &-n));
    [ca - ea, ca + ea, cb - eb, cb + eb]
}

/// The sign the support vertex along `n` takes on axis `k` (as [`Obb::support`] chose it).
fn sa_sign(o: &Obb, k: usize, n: &Vector3<f64>) -> f64 {
    if o.axes.column(k).dot(n) >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

impl Obb {
    /// The vertex farthest along `n`.
    fn support(&self, n: &Vector3<f64>) -> Vector3<f64> {
        let mut v = self.centre;
        for k in 0..3 {
            let ax = self.axes.column(k);
            let s = if ax.dot(n) >= 0.0 { 1.0 } else { -1.0 };
            v += ax * (s * self.half[k]);
        }
        v
    }
}

/// Signed distance of two boxes [m]: their distance where they are apart, minus their
/// penetration depth where they overlap (see the module documentation; exact in both cases).
pub fn signed_distance(a: &Obb, b: &Obb) -> f64 {
    signed_distance_below(a, b, f64::INFINITY).expect("below infinity")
}

/// [`signed_distance`] if it is below `cut`, else `None`, found cheaply where it is not: the
/// bounding spheres, then the separating-axis gap, bound the distance from below.
pub fn signed_distance_below(a: &Obb, b: &Obb, cut: f64) -> Option<f64> {
    if apart_by(a, b, cut) {
        return None;
    }
    signed_distance_or_bound(a, b, cut).ok()
}

/// The cheap tests that the boxes are at least `cut` apart (bounding spheres, then the face
/// normals), before any exact distance.
fn apart_by(a: &Obb, b: &Obb, cut: f64) -> bool {
    sphere_bound(a, b) >= cut || face_separated(a, b, cut)
}

/// Whether a face normal of either box separates them by at least `cut` (the distance is at
/// least any axis's separation): the cheap half of the separating-axis test.
fn face_separated(a: &Obb, b: &Obb, cut: f64) -> bool {
    let tw = b.centre - a.centre;
    let proj = |o: &Obb, n: &Vector3<f64>| {
        (0..3)
            .map(|k| o.half[k] * o.axes.column(k).dot(n).abs())
            .sum::<f64>()
    };
    (0..3).any(|k| {
        let n = a.axes.column(k).into_owned();
        tw.dot(&n).abs() - a.half[k] - proj(b, &n) >= cut
    }) || (0..3).any(|k| {
        let n = b.axes.column(k).into_owned();
        tw.dot(&n).abs() - b.half[k] - proj(a, &n) >= cut
    })
}

/// [`signed_distance`] (`Ok`) if it is below `cut`; else (`Err`) a lower bound of it that is
/// at least `cut`: the bounding spheres' distance or the separating-axis gap, whichever
/// showed it. A sweep uses the bound to skip poses at which the pair cannot come below `cut`.
pub fn signed_distance_or_bound(a: &Obb, b: &Obb, cut: f64) -> Result<f64, f64> {
    signed_distance_witnessed(a, b, cut).0
}

/// The features that realised a signed distance, turned into its direction only where it is
/// asked for ([`contact`]): the search itself only keeps the least value.
#[derive(Clone, Copy, Debug)]
enum Witness {
    /// The axis of least overlap, from a towards b (overlapping boxes: the depth's
    /// direction), with its index in [`least_overlap_axis`].
    Axis(Vector3<f64>, usize),
    /// A vertex of a, closest to b.
    VertexOfA(Vector3<f64>),
    /// A vertex of b, closest to a.
    VertexOfB(Vector3<f64>),
    /// An edge of a and an edge of b, closest to each other.
    Edges([Vector3<f64>; 4]),
}

/// [`signed_distance_or_bound`] with the features that realised the value (meaningful where
/// it is `Ok`). The values are the same arithmetic with or without the witness.
fn signed_distance_witnessed(a: &Obb, b: &Obb, cut: f64) -> (Result<f64, f64>, Witness) {
    let none = Witness::Axis(Vector3::zeros(), 0);
    let sphere = sphere_bound(a, b);
    if sphere >= cut {
        return (Err(sphere), none);
    }
    let (overlap, k) = least_overlap_axis(a, b, cut);
    let edges = cross_edges(k);
    if overlap >= 0.0 {
        let n = axis_direction(a, b, k);
        let v = if -overlap < cut {
            Ok(-overlap)
        } else {
            Err(-overlap)
        };
        return (v, Witness::Axis(n, k));
    }
    let gap = -overlap;
    if gap >= cut {
        return (Err(gap.max(sphere)), none);
    }
    let n = axis_direction(a, b, k);
    // Any pair of points bounds the distance from above and the gap from below: where the
    // support vertex of one box along the separating axis lies over the other's face, the
    // two meet and that is the distance (the common face-to-vertex case, without the
    // 160 feature pairs).
    let (sa, sb) = (a.support(&n), b.support(&-n));
    let (da, db) = (b.point_distance(&sa), a.point_distance(&sb));
    let mut quick = da.min(db);
    let mut witness = if da <= db {
        Witness::VertexOfA(sa)
    } else {
        Witness::VertexOfB(sb)
    };
    if let Some((i, j)) = edges {
        let seg = support_edges(a, b, &n, (i, j), &sa, &sb);
        let de = segment_distance(&seg[0], &seg[1], &seg[2], &seg[3]);
        if de < quick {
            witness = Witness::Edges(seg);
        }
        quick = quick.min(de);
    }
    let d = if quick <= gap * (1.0 + 1e-12) + 1e-15 {
        quick
    } else {
        let (d, w) = separated_distance(a, b, &n, gap, quick);
        if let Some(w) = w {
            witness = w;
        }
        d
    };
    if d < cut {
        (Ok(d), witness)
    } else {
        (Err(d), witness)
    }
}

/// Where two boxes' signed distance is realised: the unit direction `n` (from a towards b)
/// and a point of each box, `q - p` along `n` (apart: the closest points; overlapping: the
/// deepest points along the axis of least overlap), held in each box's own coordinates
/// (scaled by its half extents, so a point on a face stays on it as the box grows).
///
/// The signed distance is the largest gap of the boxes' projections over all directions, and
/// it is attained at these points: at first order a change of either box changes it by
/// `n . (dq - dp)`, the points moving with their boxes (the envelope theorem; the points'
/// sliding along the closest features is normal to `n`). So [`Contact::gap`] of the moved
/// boxes minus the contact's own gap, over the move, is the signed distance's derivative
/// wherever its closest features do not change (docs/model.md Sect. 7: the rows' slopes).
#[derive(Clone, Copy, Debug)]
pub struct Contact {
    /// The signed distance [m].
    pub distance: f64,
    /// Unit direction, from a towards b.
    pub n: Vector3<f64>,
    pa: Vector3<f64>,
    pb: Vector3<f64>,
}

impl Obb {
    /// `p` in the box's coordinates, scaled by its half extents.
    fn local(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let d = p - self.centre;
        Vector3::from_fn(|k, _| self.axes.column(k).dot(&d) / self.half[k])
    }

    /// The point at scaled box coordinates `u` ([`Obb::local`]).
    fn at_local(&self, u: &Vector3<f64>) -> Vector3<f64> {
        self.centre + self.axes * self.half.component_mul(u)
    }
}

impl Contact {
    /// The gap `n . (q - p)` of the contact's points carried by boxes `a` and `b` (at the
    /// boxes it was found for, the signed distance up to rounding).
    pub fn gap(&self, a: &Obb, b: &Obb) -> f64 {
        self.n.dot(&(b.at_local(&self.pb) - a.at_local(&self.pa)))
    }
}

/// The closest points of the lines through p0-p1 and q0-q1 (not parallel).
fn line_closest(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    q0: &Vector3<f64>,
    q1: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, b, e) = (d1.dot(&d1), d1.dot(&d2), d2.dot(&d2));
    let (c, f) = (d1.dot(&r), d2.dot(&r));
    let denom = a * e - b * b;
    (
        p0 + d1 * ((b * f - c * e) / denom),
        q0 + d2 * ((a * f - b * c) / denom),
    )
}

/// The signed distance of two boxes ([`signed_distance`], the same value) with where it is
/// realised.
pub fn contact(a: &Obb, b: &Obb) -> Contact {
    let (v, w) = signed_distance_witnessed(a, b, f64::INFINITY);
    contact_of(a, b, v.expect("below infinity"), w)
}

/// [`contact`] if the signed distance is below `cut`, else `None`, found as cheaply as
/// [`signed_distance_below`] finds it is not (its `distance` is that function's value).
pub fn contact_below(a: &Obb, b: &Obb, cut: f64) -> Option<Contact> {
    if apart_by(a, b, cut) {
        return None;
    }
    let (v, w) = signed_distance_witnessed(a, b, cut);
    Some(contact_of(a, b, v.ok()?, w))
}

/// The contact of the signed distance `distance` that witness `w` realised.
fn contact_of(a: &Obb, b: &Obb, distance: f64, w: Witness) -> Contact {
    let (p, q, n) = match w {
        Witness::Axis(n, k) => {
            // the deepest points: one box's support feature along the axis, the other's
            // point on the plane of its face (or edge) opposite
            let (sa, sb) = (a.support(&n), b.support(&-n));
            let (p, q) = match cross_edges(k) {
                None if k < 3 => (sb - n * distance, sb),
                None => (sa, sa + n * distance),
                Some(e) => {
                    let s = support_edges(a, b, &n, e, &sa, &sb);
                    line_closest(&s[0], &s[1], &s[2], &s[3])
                }
            };
            (p, q, n)
        }
        w => {
            let (p, q) = match w {
                Witness::VertexOfA(p) => (p, b.closest_point(&p)),
                Witness::VertexOfB(q) => (a.closest_point(&q), q),
                Witness::Edges(s) => segment_closest(&s[0], &s[1], &s[2], &s[3]),
                Witness::Axis(..) => unreachable!("matched above"),
            };
            let u = q - p;
            let len = u.norm();
            // (apart, by the separating axis's gap at least; by less than rounding, where the
            // points' difference is rounding noise, the separating axis is the direction)
            let n = if len > 1e-12 * (a.radius() + b.radius()) {
                u / len
            } else {
                axis_direction(a, b, least_overlap_axis(a, b, f64::INFINITY).1)
            };
            (p, q, n)
        }
    };
    Contact {
        distance,
        n,
        pa: a.local(&p),
        pb: b.local(&q),
    }
}

/// The distance of two boxes known to be apart along the unit axis `n` (from a towards b) by
/// `gap`, given an upper bound `upper` of it: vertex to box, edge to edge, over the features
/// that can be closest. For the closest points p of a and q of b, `|p - q| >= n.(q - p)`, so p
/// lies within `upper - gap` of a's support plane along n and q within as much of b's:
/// features wholly outside those slabs (by more than a rounding allowance) cannot be closest
/// and are left out. A vertex that comes within rounding of the gap is the distance (the
/// gap bounds it from below), as in the caller's quick test. (Not inlined: the quick test
/// settles most calls, and a caller that needs no feature search fetches none of its code.)
#[inline(never)]
fn separated_distance(
    a: &Obb,
    b: &Obb,
    n: &Vector3<f64>,
    gap: f64,
    upper: f64,
) -> (f64, Option<Witness>) {
    let (va, vb) = (a.vertices(), b.vertices());
    let pa: [f64; 8] = std::array::from_fn(|k| n.dot(&va[k]));
    let pb: [f64; 8] = std::array::from_fn(|k| n.dot(&vb[k]));
    let top_a = pa.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let bot_b = pb.iter().copied().fold(f64::INFINITY, f64::min);
    let slab = |upper: f64| {
        let slack = (upper - (bot_b - top_a)).max(0.0) + 1e-9 * (1.0 + upper.abs());
        (top_a - slack, bot_b + slack)
    };
    let (in_a, in_b) = slab(upper);
    let mut d = upper;
    let mut w = None;
    for k in 0..8 {
        if pa[k] >= in_a {
            let c = b.point_distance(&va[k]);
            if c < d {
                (d, w) = (c, Some(Witness::VertexOfA(va[k])));
            }
        }
        if pb[k] <= in_b {
            let c = a.point_distance(&vb[k]);
            if c < d {
                (d, w) = (c, Some(Witness::VertexOfB(vb[k])));
            }
        }
    }
    if d <= gap * (1.0 + 1e-12) + 1e-15 {
        return (d, w);
    }
    let (in_a, in_b) = slab(d);
    // the edges with a point in their box's slab, with their midpoints and half lengths
    // (on the stack: a box has twelve edges, and this runs in the sweeps' inner loop)
    type Edge = (Vector3<f64>, Vector3<f64>, Vector3<f64>, f64);
    let edges = |v: &[Vector3<f64>; 8], p: &[f64; 8], keep: &dyn Fn(f64) -> bool| {
        let mut out = [(Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), 0.0); 12];
        let mut n = 0;
        for k in 0..8usize {
            for bit in 0..3 {
                let l = k | (1 << bit);
                if k & (1 << bit) == 0 && (keep(p[k]) || keep(p[l])) {
                    let (p0, p1) = (v[k], v[l]);
                    out[n] = (p0, p1, (p0 + p1) * 0.5, 0.5 * (p1 - p0).norm());
                    n += 1;
                }
            }
        }
        (out, n)
    };
    let (ea, na) = edges(&va, &pa, &|x| x >= in_a);
    let (eb, nb) = edges(&vb, &pb, &|x| x <= in_b);
    let (ea, eb): (&[Edge], &[Edge]) = (&ea[..na], &eb[..nb]);
    for (p0, p1, pm, pr) in ea {
        for (q0, q1, qm, qr) in eb {
            // the segments' bounding spheres cannot beat the best so far: skip
            if (qm - pm).norm() - pr - qr >= d {
                continue;
            }
            let c = segment_distance(p0, p1, q0, q1);
            if c < d {
                (d, w) = (c, Some(Witness::Edges([*p0, *p1, *q0, *q1])));
            }
        }
    }
    (d, w)
}

/// A lower bound of [`signed_distance`] from the bounding spheres (cheap culling).
pub fn sphere_bound(a: &Obb, b: &Obb) -> f64 {
    (a.centre - b.centre).norm() - a.radius() - b.radius()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn cube(c: [f64; 3], half: f64) -> Obb {
        Obb {
            centre: Vector3::from(c),
            axes: Matrix3::identity(),
            half: Vector3::repeat(half),
        }
    }

    /// Parallel faces: unit cubes (half 0.5) 3 apart centre to centre are 2 apart; 0.8
    /// apart they overlap by 0.2 (closed form).
    #[test]
    fn parallel_faces_distance_and_depth() {
        let a = cube([0.0; 3], 0.5);
        assert!((signed_distance(&a, &cube([3.0, 0.0, 0.0], 0.5)) - 2.0).abs() < 1e-14);
        assert!((signed_distance(&a, &cube([0.8, 0.0, 0.0], 0.5)) + 0.2).abs() < 1e-14);
        // offset sideways but still face to face: the gap is the same
        assert!((signed_distance(&a, &cube([3.0, 0.3, -0.2], 0.5)) - 2.0).abs() < 1e-14);
    }

    /// Vertex against vertex along the diagonal: cubes at (2, 2, 2) apart have the gap
    /// sqrt(3) (2 - 1) = sqrt(3), which no single face normal shows (the SAT bound is 1).
    #[test]
    fn corner_to_corner_is_the_euclidean_distance() {
        let a = cube([0.0; 3], 0.5);
        let b = cube([2.0, 2.0, 2.0], 0.5);
        assert!((signed_distance(&a, &b) - 3f64.sqrt()).abs() < 1e-14);
        assert!((-least_overlap(&a, &b) - 1.0).abs() < 1e-14);
    }

    /// A cube turned 45 degrees about z meets a face with its edge: centre distance c, the
    /// edge reaches sqrt(2)/2 towards the face at 0.5 from the other centre, so the gap is
    /// c - 0.5 - sqrt(2)/2 (closed form), and the overlap is the same expression negative.
    #[test]
    fn rotated_box_against_a_face() {
        let a = cube([0.0; 3], 0.5);
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_4);
        for c in [1.5, 1.1, 1.0] {
            let b = Obb {
                axes: *r.matrix(),
                ..cube([c, 0.0, 0.0], 0.5)
            };
            let expect = c - 0.5 - 0.5 * 2f64.sqrt();
            assert!((signed_distance(&a, &b) - expect).abs() < 1e-13, "c {c}");
        }
    }

    /// Edge against edge: two long thin bars crossing at right angles, one along x at
    /// z = 0, one along y at z = g + 2 h: their gap is g exactly; crossing each other
    /// (g < 0) the depth is -g.
    #[test]
    fn crossing_edges() {
        let h = 0.05;
        let bar = |axis: Vector3<f64>, z: f64| Obb {
            centre: Vector3::new(0.0, 0.0, z),
            axes: Matrix3::from_columns(&[axis, Vector3::z().cross(&axis), Vector3::z()]),
            half: Vector3::new(1.0, h, h),
        };
        for g in [0.3, 0.01, -0.02] {
            let a = bar(Vector3::x(), 0.0);
            let b = bar(Vector3::y(), g + 2.0 * h);
            assert!((signed_distance(&a, &b) - g).abs() < 1e-13, "g {g}");
        }
        // turned 45 degrees about x, the lower bar offers an edge: gap g - (sqrt(2) - 1) h
        let r = Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_4);
        let a = bar(Vector3::x(), 0.0).moved(r.matrix(), &Vector3::zeros());
        let b = bar(Vector3::y(), 0.3 + 2.0 * h);
        let expect = 0.3 + h - 2f64.sqrt() * h;
        assert!((signed_distance(&a, &b) - expect).abs() < 1e-13);
    }

    #[test]
    fn segment_distance_closed_forms() {
        let v = |x: f64, y: f64, z: f64| Vector3::new(x, y, z);
        // skew lines crossing at distance 1
        assert!(
            (segment_distance(
                &v(-1., 0., 0.),
                &v(1., 0., 0.),
                &v(0., -1., 1.),
                &v(0., 1., 1.)
            ) - 1.0)
                .abs()
                < 1e-15
        );
        // parallel, overlapping: distance 2
        assert!(
            (segment_distance(
                &v(0., 0., 0.),
                &v(1., 0., 0.),
                &v(0.5, 2., 0.),
                &v(3., 2., 0.)
            ) - 2.0)
                .abs()
                < 1e-15
        );
        // collinear apart: end to end 1
        assert!(
            (segment_distance(
                &v(0., 0., 0.),
                &v(1., 0., 0.),
                &v(2., 0., 0.),
                &v(3., 0., 0.)
            ) - 1.0)
                .abs()
                < 1e-15
        );
    }

    fn random_box(rng: &mut impl rand::Rng) -> Obb {
        let axis = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let r = Rotation3::from_scaled_axis(axis * 2.0);
        Obb {
            centre: Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ),
            axes: *r.matrix(),
            half: Vector3::new(
                rng.random_range(0.05..0.6),
                rng.random_range(0.05..0.6),
                rng.random_range(0.05..0.6),
            ),
        }
    }

    /// Properties: symmetric in its arguments, invariant under a rigid motion of both boxes,
    /// never below the sphere bound, and where apart equal to a brute-force distance of
    /// sampled surface points to the other box (from above, to the sampling's resolution).
    #[test]
    fn properties_symmetry_invariance_bounds() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut apart = 0;
        for _ in 0..400 {
            let a = random_box(&mut rng);
            let b = random_box(&mut rng);
            let d = signed_distance(&a, &b);
            assert!((d - signed_distance(&b, &a)).abs() < 1e-12);
            let r = Rotation3::from_scaled_axis(Vector3::new(0.3, -1.1, 0.7));
            let t = Vector3::new(0.2, -5.0, 1.0);
            let dm = signed_distance(&a.moved(r.matrix(), &t), &b.moved(r.matrix(), &t));
            assert!((d - dm).abs() < 1e-12);
            assert!(d >= sphere_bound(&a, &b) - 1e-12);
            if d > 0.0 {
                apart += 1;
                // sample a's surface densely; every sample's distance to b is >= d, and the
                // least comes within the grid resolution of d
                let n = 24;
                let mut best = f64::INFINITY;
                for face in 0..6 {
                    let (k, s) = (face / 2, if face % 2 == 0 { 1.0 } else { -1.0 });
                    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
                    for p in 0..=n {
                        for q in 0..=n {
                            let u = -1.0 + 2.0 * p as f64 / n as f64;
                            let v = -1.0 + 2.0 * q as f64 / n as f64;
                            let pt = a.centre
                                + a.axes.column(k) * (s * a.half[k])
                                + a.axes.column(i) * (u * a.half[i])
                                + a.axes.column(j) * (v * a.half[j]);
                            best = best.min(b.point_distance(&pt));
                        }
                    }
                }
                assert!(best >= d - 1e-12, "sample {best} below {d}");
                let res = 2.0 * a.half.max() / n as f64;
                assert!(best <= d + res, "{best} vs {d}");
            } else {
                // overlapping: moving b by the depth plus a little along some direction
                // separates them, by less does not along any of the candidate axes
                assert!(least_overlap(&a, &b) >= 0.0);
            }
        }
        assert!(apart > 50, "{apart}");
    }

    /// Brute force (no pruning): every vertex of either box to the other box and every edge of
    /// one to every edge of the other.
    fn enumerated_distance(a: &Obb, b: &Obb) -> f64 {
        let edges = |o: &Obb| {
            let v = o.vertices();
            let mut e = Vec::new();
            for k in 0..8usize {
                for bit in 0..3 {
                    if k & (1 << bit) == 0 {
                        e.push((v[k], v[k | (1 << bit)]));
                    }
                }
            }
            e
        };
        let mut d = f64::INFINITY;
        for v in a.vertices() {
            d = d.min(b.point_distance(&v));
        }
        for v in b.vertices() {
            d = d.min(a.point_distance(&v));
        }
        for (p0, p1) in edges(a) {
            for (q0, q1) in edges(b) {
                d = d.min(segment_distance(&p0, &p1, &q0, &q1));
            }
        }
        d
    }

    /// The pruned distance of separated boxes (slabs along the separating axis, the vertex
    /// exit) equals the brute-force enumeration of all 16 vertex-box and 144 edge-edge
    /// features, to 1e-12 m, for random boxes and for nearly parallel long members (the
    /// mechanism's usual pairs, where the pruning leaves out most features).
    #[test]
    fn pruned_distance_equals_the_full_enumeration() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(19);
        let mut checked = 0;
        for case in 0..600 {
            let (a, b) = if case % 2 == 0 {
                (random_box(&mut rng), random_box(&mut rng))
            } else {
                // two bars side by side, each turned a little
                let turn = |rng: &mut rand_chacha::ChaCha8Rng| {
                    *Rotation3::from_scaled_axis(Vector3::new(
                        rng.random_range(-0.05..0.05),
                        rng.random_range(-0.05..0.05),
                        rng.random_range(-0.05..0.05),
                    ))
                    .matrix()
                };
                let bar = |c: [f64; 3], r: Matrix3<f64>| Obb {
                    centre: Vector3::from(c),
                    axes: r,
                    half: Vector3::new(0.1, 0.01, 0.02),
                };
                let ta = turn(&mut rng);
                let tb = turn(&mut rng);
                let off = [
                    rng.random_range(-0.15..0.15),
                    rng.random_range(0.021..0.06),
                    rng.random_range(-0.03..0.03),
                ];
                (bar([0.0; 3], ta), bar(off, tb))
            };
            let d = signed_distance(&a, &b);
            if d > 0.0 {
                checked += 1;
                let e = enumerated_distance(&a, &b);
                assert!((d - e).abs() <= 1e-12, "case {case}: {d} vs {e}");
            }
        }
        assert!(checked > 300, "{checked}");
    }

    /// Closed form: unit cubes 3 apart along x (distance 1) and overlapping by 0.5 (depth
    /// 0.5). The direction is +x in both; growing a's half extent along x by `e` lowers the
    /// contact's gap by exactly `e` (the derivative -1 of the distance, and of minus the depth).
    #[test]
    fn contact_of_parallel_faces() {
        for (offset, s) in [(3.0, 1.0), (1.5, -0.5)] {
            let (a, b) = (cube([0.0; 3], 1.0), cube([offset, 0.2, -0.1], 1.0));
            let c = contact(&a, &b);
            assert!((c.distance - s).abs() < 1e-15, "{}", c.distance);
            assert!((c.n - Vector3::x()).norm() < 1e-15, "{}", c.n);
            let mut grown = a;
            grown.half[0] += 1e-3;
            let slope = (c.gap(&grown, &b) - c.gap(&a, &b)) / 1e-3;
            assert!((slope + 1.0).abs() < 1e-12, "{slope}");
        }
    }

    /// The contact's points realise the signed distance (their gap along its direction is
    /// the value, to 1e-12 m), and the value is the largest projection gap over all
    /// directions: 200 random directions never separate the boxes by more (apart: by more
    /// than their distance; overlapping: by less than their depth), for 300 random pairs.
    #[test]
    fn contact_realises_the_largest_gap() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        let proj = |o: &Obb, n: &Vector3<f64>| {
            (0..3)
                .map(|k| o.half[k] * o.axes.column(k).dot(n).abs())
                .sum::<f64>()
        };
        let (mut apart, mut overlapping) = (0, 0);
        for case in 0..300 {
            let (a, b) = (random_box(&mut rng), random_box(&mut rng));
            let c = contact(&a, &b);
            assert_eq!(c.distance.to_bits(), signed_distance(&a, &b).to_bits());
            assert!((c.n.norm() - 1.0).abs() < 1e-12);
            let g = c.gap(&a, &b);
            assert!(
                (g - c.distance).abs() < 1e-12,
                "case {case}: gap {g} vs {}",
                c.distance
            );
            for _ in 0..200 {
                let m = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
                .normalize();
                let gap = m.dot(&(b.centre - a.centre)) - proj(&a, &m) - proj(&b, &m);
                assert!(gap <= c.distance + 1e-12, "case {case}");
            }
            if c.distance > 0.0 {
                apart += 1;
            } else {
                overlapping += 1;
            }
        }
        assert!(
            apart > 50 && overlapping > 50,
            "{apart} apart, {overlapping} overlapping"
        );
    }

    /// The envelope theorem on random pairs: the contact's gap, its points carried by the
    /// moved boxes, changes as the signed distance does. Each box is moved, turned and
    /// resized along a random direction of its 9 parameters; the slope is compared with a
    /// central difference of the exact signed distance (step 1e-6, tolerance 1e-5 of the
    /// motion's size), where the two one-sided differences agree (no kink between them: a
    /// change of the closest features).
    #[test]
    fn the_contact_gap_has_the_signed_distance_slope() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let (mut apart, mut overlapping) = (0, 0);
        for case in 0..300 {
            let (a, b) = (random_box(&mut rng), random_box(&mut rng));
            let mut r = |k: f64| {
                Vector3::new(
                    rng.random_range(-k..k),
                    rng.random_range(-k..k),
                    rng.random_range(-k..k),
                )
            };
            let (ta, wa, ha) = (r(1.0), r(1.0), r(0.5));
            let (tb, wb, hb) = (r(1.0), r(1.0), r(0.5));
            let at = |o: &Obb, t: &Vector3<f64>, w: &Vector3<f64>, h: &Vector3<f64>, e: f64| Obb {
                centre: o.centre + t * e,
                axes: *Rotation3::from_scaled_axis(w * e).matrix() * o.axes,
                half: o.half + h * e,
            };
            let moved = |e: f64| (at(&a, &ta, &wa, &ha, e), at(&b, &tb, &wb, &hb, e));
            let s = |e: f64| {
                let (a, b) = moved(e);
                signed_distance(&a, &b)
            };
            let step = 1e-6;
            let (fwd, bwd) = ((s(step) - s(0.0)) / step, (s(0.0) - s(-step)) / step);
            if (fwd - bwd).abs() > 1e-5 {
                continue; // a kink within the step
            }
            let c = contact(&a, &b);
            let h = 1e-7;
            let (ah, bh) = moved(h);
            let slope = (c.gap(&ah, &bh) - c.gap(&a, &b)) / h;
            assert!(
                (slope - 0.5 * (fwd + bwd)).abs() < 1e-5,
                "case {case} (distance {}): {slope} vs {fwd} / {bwd}",
                c.distance
            );
            if c.distance > 0.0 {
                apart += 1;
            } else {
                overlapping += 1;
            }
        }
        assert!(
            apart > 150 && overlapping > 40,
            "{apart} apart, {overlapping} overlapping"
        );
    }

    /// Self-consistency: a box turned about x or y by the structured products is the box
    /// [`Obb::moved`] by the full ones (equal values: `==` takes a zero's two signs as one),
    /// at angles across and beyond the workspace's.
    #[test]
    fn turns_about_x_and_y_are_the_full_products() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let z = Vector3::zeros();
        for _ in 0..200 {
            let b = random_box(&mut rng);
            let a = rng.random_range(-1.5..1.5);
            for (r, t) in [
                (
                    crate::kinematics::rx(a),
                    b.turned_about_x(&crate::kinematics::rx(a)),
                ),
                (
                    crate::kinematics::ry(a),
                    b.turned_about_y(&crate::kinematics::ry(a)),
                ),
            ] {
                let m = b.moved(&r, &z);
                assert!(m.centre == t.centre && m.axes == t.axes && m.half == t.half);
            }
        }
    }

    /// Self-consistency: the vertices built from the scaled half edges are the corners
    /// `centre + sum_i s_i half_i axis_i` summed vertex by vertex (the formula they replaced),
    /// bit for bit, and the vertex shift is the largest of the corners' distances, bit for bit.
    #[test]
    fn vertices_are_the_corner_sums_bit_for_bit() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..200 {
            let (a, b) = (random_box(&mut rng), random_box(&mut rng));
            let corner = |o: &Obb, k: usize| {
                let s = |i: usize| if k & (1 << i) != 0 { 1.0 } else { -1.0 };
                o.centre
                    + o.axes.column(0) * (s(0) * o.half[0])
                    + o.axes.column(1) * (s(1) * o.half[1])
                    + o.axes.column(2) * (s(2) * o.half[2])
            };
            let v = a.vertices();
            for (k, p) in v.iter().enumerate() {
                let q = corner(&a, k);
                assert!(
                    (0..3).all(|i| p[i].to_bits() == q[i].to_bits()),
                    "vertex {k}"
                );
            }
            let largest = (0..8)
                .map(|k| (corner(&a, k) - corner(&b, k)).norm())
                .fold(0.0, f64::max);
            assert_eq!(a.vertex_shift(&b).to_bits(), largest.to_bits());
        }
    }

    /// Replacing a box by another changes its signed distance to a third by at most their
    /// vertex shift (the bound the clearance search relies on between two designs), apart or
    /// overlapping.
    #[test]
    fn vertex_shift_bounds_the_change_of_the_signed_distance() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        for _ in 0..400 {
            let a = random_box(&mut rng);
            let b = random_box(&mut rng);
            let r = Rotation3::from_scaled_axis(Vector3::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
            ));
            let b2 = Obb {
                centre: b.centre
                    + Vector3::new(
                        rng.random_range(-0.05..0.05),
                        rng.random_range(-0.05..0.05),
                        rng.random_range(-0.05..0.05),
                    ),
                axes: r.matrix() * b.axes,
                half: b.half.map(|h| h * rng.random_range(0.8..1.2)),
            };
            let change = (signed_distance(&a, &b2) - signed_distance(&a, &b)).abs();
            assert!(
                change <= b.vertex_shift(&b2) + 1e-12,
                "{change} > {}",
                b.vertex_shift(&b2)
            );
        }
    }

    /// Continuity: sliding one box through the other, the signed distance changes by at most
    /// the slide (it is 1-Lipschitz in a translation).
    #[test]
    fn continuous_in_a_translation() {
        let a = cube([0.0; 3], 0.5);
        let r = Rotation3::from_scaled_axis(Vector3::new(0.4, 0.2, -0.3));
        let mut prev: Option<f64> = None;
        for k in 0..=400 {
            let x = -2.0 + 4.0 * k as f64 / 400.0;
            let b = Obb {
                axes: *r.matrix(),
                ..cube([x, 0.3, 0.1], 0.3)
            };
            let d = signed_distance(&a, &b);
            if let Some(p) = prev {
                assert!((d - p).abs() <= 0.01 + 1e-12, "jump at {x}: {p} -> {d}");
            }
            prev = Some(d);
        }
    }
}
