//! The design of the `seed-2015` reconstruction (docs/model.md Sect. 2): the design parameters,
//! the seven section groups, material and plates, with the paper's Table 1 as default.

use serde::{Deserialize, Serialize};

use crate::fe::{Material, Rect};

/// A rigid sub-plate centred at P: mass and principal inertias about (u, v, w).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plate {
    /// Mass [kg].
    pub mass: f64,
    /// Principal inertias (I_u, I_v, I_w) [kg m^2].
    pub inertia: [f64; 3],
}

/// A rigid payload on sub-plate I: the spindle and tool (issue 23; docs/model.md Sect. 2,
/// "Payload"), the study's `[payload]`. It moves with sub-plate I; it is carried, not built,
/// so it is not part of [`Design::mass`] (the capped mass).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Payload {
    /// Mass [kg].
    pub mass_kg: f64,
    /// Its centre of gravity along the tool axis w from P [m] (positive along w).
    #[serde(default)]
    pub cg_offset_m: f64,
    /// Principal inertias about its centre of gravity along u, v, w (the platform frame of
    /// sub-plate I) [kg m^2].
    #[serde(default)]
    pub inertia_kg_m2: [f64; 3],
}

/// The drives and their second bearings as they are (issue 23; docs/model.md Sect. 4,
/// "Drives"), the study's `[drives]`: absent keys are rigid (the paper's clamped drives).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drives {
    /// Torsional stiffness of each drive (C1, C2) about its axis [N m/rad].
    #[serde(default)]
    pub torsion_nm_per_rad: Option<f64>,
    /// Tilting stiffness of each second bearing about both axes normal to its shaft
    /// [N m/rad].
    #[serde(default)]
    pub bearing_moment_nm_per_rad: Option<f64>,
}

/// `keys` and `key_mut` of a table of optional stiffnesses (`[drives]`, `[joints]`) from one
/// list of its fields, so that the two cannot disagree.
macro_rules! stiffness_table_keys {
    ($ty:ident, $table:literal, [$($field:ident),+ $(,)?]) => {
        impl $ty {
            /// The study keys with their values, in the documented order.
            pub fn keys(&self) -> [(&'static str, Option<f64>); [$(stringify!($field)),+].len()] {
                [$((concat!($table, ".", stringify!($field)), self.$field)),+]
            }

            /// The value of a study key of `keys`, mutable.
            pub fn key_mut(&mut self, key: &str) -> Option<&mut Option<f64>> {
                $(if key == concat!($table, ".", stringify!($field)) {
                    return Some(&mut self.$field);
                })+
                None
            }
        }
    };
}

stiffness_table_keys!(
    Drives,
    "drives",
    [torsion_nm_per_rad, bearing_moment_nm_per_rad]
);

/// The joints as they are built (issue 23; docs/model.md Sect. 4, "Joints"), the study's
/// `[joints]`: each key the stiffness of one joint kind in directions the ideal joint holds
/// rigid; an absent key keeps those directions rigid (exact elimination, the paper's joints).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Joints {
    /// The R joints at B_i: tilting stiffness about both axes normal to the pin [N m/rad].
    #[serde(default)]
    pub revolute_moment_nm_per_rad: Option<f64>,
    /// The R joints at B_i: stiffness normal to the pin, both directions [N/m].
    #[serde(default)]
    pub revolute_radial_n_per_m: Option<f64>,
    /// The R joints at B_i: stiffness along the pin [N/m].
    #[serde(default)]
    pub revolute_axial_n_per_m: Option<f64>,
    /// The S joints at A_i: stiffness in every direction [N/m].
    #[serde(default)]
    pub spherical_n_per_m: Option<f64>,
    /// The articulated R joint at P: tilting stiffness about u and v (both axes normal to its
    /// axis w) [N m/rad].
    #[serde(default)]
    pub platform_moment_nm_per_rad: Option<f64>,
}

stiffness_table_keys!(
    Joints,
    "joints",
    [
        revolute_moment_nm_per_rad,
        revolute_radial_n_per_m,
        revolute_axial_n_per_m,
        spherical_n_per_m,
        platform_moment_nm_per_rad,
    ]
);

/// Everything that defines one machine (all lengths in m).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Design {
    /// |PA1| = |OB1| [m].
    pub r1: f64,
    /// |PA2| = |OB2| [m].
    pub r2: f64,
    /// Length of the driven links [m].
    pub l_ab: f64,
    /// Clearance between B's ring and A's arms: x_A = r2 + c_a [m].
    pub c_a: f64,
    /// Clearance between A's crossbar ends and B's long sides: h_B = r1 + c_b [m].
    pub c_b: f64,
    /// Depth of A's yoke below O [m].
    pub h_a: f64,
    /// A e1/e4 (arms), width along y.
    pub a_arm: Rect,
    /// A e2/e3 (base), width along y.
    pub a_base: Rect,
    /// A e5 (post), width along y.
    pub a_post: Rect,
    /// A e6/e7 (crossbar), width along x.
    pub a_cross: Rect,
    /// B e1/e4/e5/e8 (along x), width in plane (y), height along z.
    pub b_short: Rect,
    /// B e2/e3/e6/e7 (along y), width in plane (x), height along z.
    pub b_long: Rect,
    /// Driven links, height along the pin axis.
    pub link: Rect,
    pub material: Material,
    /// Sub-plate I (carries A1, A3 and the tool).
    pub plate1: Plate,
    /// Sub-plate II (carries A2, A4).
    pub plate2: Plate,
    /// The payload on sub-plate I, if any (set from the study's `[payload]`, never read from
    /// `[design]`; not serialised, so that results without one are unchanged).
    #[serde(skip)]
    pub payload: Option<Payload>,
    /// The drives' compliance (set from the study's `[drives]`; not serialised). `None`: rigid.
    #[serde(skip)]
    pub drives: Option<Drives>,
    /// The joints' compliance (set from the study's `[joints]`; not serialised). `None`:
    /// rigid.
    #[serde(skip)]
    pub joints: Option<Joints>,
}

impl Design {
    /// Every support and joint stiffness the design sets (`[drives]`, then `[joints]`), by
    /// study key.
    pub fn support_keys(&self) -> Vec<(&'static str, f64)> {
        let drives = self.drives.map(|d| d.keys().to_vec()).unwrap_or_default();
        let joints = self.joints.map(|j| j.keys().to_vec()).unwrap_or_default();
        drives
            .into_iter()
            .chain(joints)
            .filter_map(|(k, v)| Some((k, v?)))
            .collect()
    }

    /// The value of a key of [`Design::support_keys`], mutable (`None`: its table is not
    /// set, or no such key).
    pub fn support_key_mut(&mut self, key: &str) -> Option<&mut Option<f64>> {
        if key.starts_with("drives.") {
            self.drives.as_mut()?.key_mut(key)
        } else {
            self.joints.as_mut()?.key_mut(key)
        }
    }
}

impl Default for Design {
    /// The paper's Table 1 (with G corrected to 7.94e10 Pa).
    fn default() -> Self {
        Design {
            r1: 0.06,
            r2: 0.0625,
            l_ab: 0.1675,
            c_a: 0.0175,
            c_b: 0.026,
            h_a: 0.105,
            a_arm: Rect::new(0.014, 0.070),
            a_base: Rect::new(0.023, 0.055),
            a_post: Rect::new(0.036, 0.070),
            a_cross: Rect::new(0.047, 0.060),
            b_short: Rect::new(0.015, 0.033),
            b_long: Rect::new(0.025, 0.033),
            link: Rect::new(0.019, 0.026),
            material: Material::default(),
            plate1: Plate {
                mass: 5.4,
                inertia: [0.04, 0.04, 0.06],
            },
            plate2: Plate {
                mass: 3.27,
                inertia: [0.01, 0.01, 0.03],
            },
            payload: None,
            drives: None,
            joints: None,
        }
    }
}

/// The section groups, in study-key order.
pub const GROUPS: [&str; 7] = [
    "a_arm", "a_base", "a_post", "a_cross", "b_short", "b_long", "link",
];

/// The 17 design variables an optimisation study may free, in canonical order.
pub const VARIABLES: [&str; 17] = [
    "r1",
    "r2",
    "l_ab",
    "a_arm.w",
    "a_arm.h",
    "a_base.w",
    "a_base.h",
    "a_post.w",
    "a_post.h",
    "a_cross.w",
    "a_cross.h",
    "b_short.w",
    "b_short.h",
    "b_long.w",
    "b_long.h",
    "link.w",
    "link.h",
];

/// Design errors.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum DesignError {
    #[error("unknown design key `{key}` (expected one of: {})", VARIABLES.join(", "))]
    UnknownKey { key: String },
    #[error("impossible geometry: {0}")]
    Geometry(String),
}

/// A design variable resolved from its study key once ([`Field::of`]): set and read without
/// parsing the key again (a solver builds a design from its variables thousands of times).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    R1,
    R2,
    LAb,
    /// A section's width (`false`) or height (`true`), sections in the order of [`GROUPS`].
    Section(u8, bool),
}

impl Field {
    /// The variable a study key names.
    pub fn of(key: &str) -> Result<Field, DesignError> {
        let unknown = || DesignError::UnknownKey { key: key.into() };
        Ok(match key {
            "r1" => Field::R1,
            "r2" => Field::R2,
            "l_ab" => Field::LAb,
            _ => {
                let (g, f) = key.split_once('.').ok_or_else(unknown)?;
                let i = GROUPS.iter().position(|s| *s == g).ok_or_else(unknown)?;
                let h = match f {
                    "w" => false,
                    "h" => true,
                    _ => return Err(unknown()),
                };
                Field::Section(i as u8, h)
            }
        })
    }
}

impl Design {
    fn rect(&self, g: &str) -> Option<Rect> {
        let i = GROUPS.iter().position(|s| *s == g)?;
        Some(self.section(i as u8))
    }

    fn section(&self, i: u8) -> Rect {
        match i {
            0 => self.a_arm,
            1 => self.a_base,
            2 => self.a_post,
            3 => self.a_cross,
            4 => self.b_short,
            5 => self.b_long,
            _ => self.link,
        }
    }

    fn section_mut(&mut self, i: u8) -> &mut Rect {
        match i {
            0 => &mut self.a_arm,
            1 => &mut self.a_base,
            2 => &mut self.a_post,
            3 => &mut self.a_cross,
            4 => &mut self.b_short,
            5 => &mut self.b_long,
            _ => &mut self.link,
        }
    }

    /// Value of a resolved design variable.
    pub fn field(&self, f: Field) -> f64 {
        match f {
            Field::R1 => self.r1,
            Field::R2 => self.r2,
            Field::LAb => self.l_ab,
            Field::Section(i, true) => self.section(i).h,
            Field::Section(i, false) => self.section(i).w,
        }
    }

    /// Set a resolved design variable.
    pub fn set_field(&mut self, f: Field, v: f64) {
        match f {
            Field::R1 => self.r1 = v,
            Field::R2 => self.r2 = v,
            Field::LAb => self.l_ab = v,
            Field::Section(i, true) => self.section_mut(i).h = v,
            Field::Section(i, false) => self.section_mut(i).w = v,
        }
    }

    /// Value of a design variable by its study key (`r1`, `a_arm.w`, ...).
    pub fn get(&self, key: &str) -> Result<f64, DesignError> {
        Ok(self.field(Field::of(key)?))
    }

    /// Set a design variable by its study key.
    pub fn set(&mut self, key: &str, v: f64) -> Result<(), DesignError> {
        self.set_field(Field::of(key)?, v);
        Ok(())
    }

    /// Derived lengths (docs/model.md Sect. 2): `x_A = r2 + c_A`, `h_B = r1 + c_B`.
    pub fn x_a(&self) -> f64 {
        self.r2 + self.c_a
    }

    pub fn h_b(&self) -> f64 {
        self.r1 + self.c_b
    }

    /// Beam groups with their multiplicity and segment length:
    /// `(group, count, length)`; the mass of a group is `rho w h L count`.
    pub fn segments(&self) -> [(&'static str, f64, f64); 7] {
        [
            ("a_arm", 2.0, self.h_a),
            ("a_base", 2.0, self.x_a()),
            ("a_post", 1.0, self.h_a),
            ("a_cross", 2.0, self.r1),
            ("b_short", 4.0, self.r2),
            ("b_long", 4.0, self.h_b()),
            ("link", 4.0, self.l_ab),
        ]
    }

    /// Slenderness of every beam group: `(group, span, larger section side)`, the span being
    /// the group's segment length ([`Design::segments`], node to node). Below about 2 a
    /// member is a block rather than a beam, and no beam theory describes it well.
    pub fn slenderness(&self) -> [(&'static str, f64, f64); 7] {
        self.segments().map(|(g, _, len)| {
            let r = self.rect(g).unwrap();
            (g, len, r.w.max(r.h))
        })
    }

    /// The span of a beam group as `constant + key` (slope 1 in the length variable `key`,
    /// if any; [`Design::segments`]), for linear slenderness constraints.
    pub fn span_terms(&self, group: &str) -> Option<(f64, Option<&'static str>)> {
        let (_, _, len) = self.segments().into_iter().find(|s| s.0 == group)?;
        let key = Self::length_key(group);
        let c = match key {
            Some(k) => len - self.get(k).ok()?,
            None => len,
        };
        Some((c, key))
    }

    /// Mass of the beams by component: (A, B, links) [kg].
    pub fn beam_masses(&self) -> (f64, f64, f64) {
        let rho = self.material.rho;
        let mut a = 0.0;
        let mut b = 0.0;
        let mut l = 0.0;
        for (g, n, len) in self.segments() {
            let m = rho * self.rect(g).unwrap().area() * len * n;
            match &g[..1] {
                "a" => a += m,
                "b" => b += m,
                _ => l += m,
            }
        }
        (a, b, l)
    }

    /// Total mass, beams plus plates [kg]. Exact: every segment is a prism.
    pub fn mass(&self) -> f64 {
        let (a, b, l) = self.beam_masses();
        a + b + l + self.plate1.mass + self.plate2.mass
    }

    /// The length variable a beam group's segment length grows with (slope 1), if any.
    fn length_key(group: &str) -> Option<&'static str> {
        match group {
            "a_cross" | "b_long" => Some("r1"),
            "a_base" | "b_short" => Some("r2"),
            "link" => Some("l_ab"),
            _ => None,
        }
    }

    /// d^2 mass / d key_i d key_j for `keys` (analytic), row-major `keys.len()` squared. The
    /// mass `sum rho n w h L` is linear in each variable, so only the products w*h, w*L and
    /// h*L have second derivatives: `rho n L`, `rho n h`, `rho n w`.
    pub fn mass_hessian(&self, keys: &[&str]) -> Result<Vec<f64>, DesignError> {
        let rho = self.material.rho;
        let k = keys.len();
        let mut h = vec![0.0; k * k];
        // (group, field) of each key, or the length key itself
        fn split<'k>(
            d: &Design,
            key: &'k str,
        ) -> Result<(Option<&'k str>, Option<&'k str>), DesignError> {
            match key {
                "r1" | "r2" | "l_ab" => Ok((None, None)),
                _ => {
                    let (g, f) = key
                        .split_once('.')
                        .ok_or_else(|| DesignError::UnknownKey { key: key.into() })?;
                    if d.rect(g).is_none() || !(f == "w" || f == "h") {
                        return Err(DesignError::UnknownKey { key: key.into() });
                    }
                    Ok((Some(g), Some(f)))
                }
            }
        }
        for i in 0..k {
            for j in 0..k {
                let (gi, fi) = split(self, keys[i])?;
                let (gj, fj) = split(self, keys[j])?;
                let v = match ((gi, fi), (gj, fj)) {
                    ((Some(g1), Some(f1)), (Some(g2), Some(f2))) if g1 == g2 && f1 != f2 => {
                        let (_, n, len) = *self.segments().iter().find(|s| s.0 == g1).unwrap();
                        rho * n * len
                    }
                    ((Some(g), Some(f)), (None, _)) | ((None, _), (Some(g), Some(f))) => {
                        let lk = if gi.is_none() { keys[i] } else { keys[j] };
                        if Self::length_key(g) == Some(lk) {
                            let (_, n, _) = *self.segments().iter().find(|s| s.0 == g).unwrap();
                            let r = self.rect(g).unwrap();
                            rho * n * if f == "w" { r.h } else { r.w }
                        } else {
                            0.0
                        }
                    }
                    _ => 0.0,
                };
                h[i * k + j] = v;
            }
        }
        Ok(h)
    }

    /// d mass / d key for each of `keys` (analytic).
    pub fn mass_gradient(&self, keys: &[&str]) -> Result<Vec<f64>, DesignError> {
        let rho = self.material.rho;
        let area = |g: &str| self.rect(g).unwrap().area();
        keys.iter()
            .map(|&k| {
                Ok(match k {
                    // r1 enters a_cross (L = r1) and b_long (L = r1 + c_b).
                    "r1" => rho * (2.0 * area("a_cross") + 4.0 * area("b_long")),
                    // r2 enters a_base (L = r2 + c_a) and b_short (L = r2).
                    "r2" => rho * (2.0 * area("a_base") + 4.0 * area("b_short")),
                    "l_ab" => rho * 4.0 * area("link"),
                    _ => {
                        let (g, f) = k
                            .split_once('.')
                            .ok_or_else(|| DesignError::UnknownKey { key: k.into() })?;
                        let (_, n, len) = *self
                            .segments()
                            .iter()
                            .find(|s| s.0 == g)
                            .ok_or_else(|| DesignError::UnknownKey { key: k.into() })?;
                        let r = self.rect(g).unwrap();
                        let other = match f {
                            "w" => r.h,
                            "h" => r.w,
                            _ => return Err(DesignError::UnknownKey { key: k.into() }),
                        };
                        rho * other * len * n
                    }
                })
            })
            .collect()
    }

    /// Geometric feasibility, checked before any FE model is built. The rules and why:
    /// - every size and length is positive and finite;
    /// - each driven link 1/3 clears B's short sides: `link.w / 2 + b_short.w / 2 <= c_b`
    ///   (link 1 stands at |y| = r1, B's short side at |y| = r1 + c_b);
    /// - A's crossbar fits inside B's ring: `a_cross.w / 2 < r2 - b_long.w / 2`;
    /// - the links clear sub-plate I's hub region: `l_ab > a_cross.h / 2 + link.h`.
    pub fn check_geometry(&self) -> Result<(), DesignError> {
        self.check_geometry_keys().map_err(|(_, e)| e)
    }

    /// The linear rules of [`Design::check_geometry`] beyond positivity, as
    /// `(name, terms, upper)`: sum(coefficient * value of key) <= upper. The strict rules
    /// (`<` in the check) give `upper` just below the limit.
    pub fn geometry_rules(&self) -> Vec<(&'static str, Vec<(&'static str, f64)>, f64)> {
        let strict = 1e-9;
        vec![
            (
                "links 1/3 clear B's short sides",
                vec![("link.w", 0.5), ("b_short.w", 0.5)],
                self.c_b,
            ),
            (
                "A's crossbar fits inside B's ring",
                vec![("a_cross.w", 0.5), ("b_long.w", 0.5), ("r2", -1.0)],
                -strict,
            ),
            (
                "l_ab clears the crossbar",
                vec![("a_cross.h", 0.5), ("link.h", 1.0), ("l_ab", -1.0)],
                -strict,
            ),
        ]
    }

    /// [`Design::check_geometry`] that also names the design keys of the violated rule
    /// (study keys such as `link.w`, `c_b`), the first being the most likely culprit.
    pub fn check_geometry_keys(&self) -> Result<(), (Vec<&'static str>, DesignError)> {
        for (k, v) in [
            ("r1", self.r1),
            ("r2", self.r2),
            ("l_ab", self.l_ab),
            ("c_a", self.c_a),
            ("c_b", self.c_b),
            ("h_a", self.h_a),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err((
                    vec![k],
                    DesignError::Geometry(format!("{k} = {v} must be positive")),
                ));
            }
        }
        for (i, g) in GROUPS.iter().enumerate() {
            // (by index: the solver's feasibility screens check every point they consider)
            let r = self.section(i as u8);
            if !(r.w > 0.0 && r.w.is_finite() && r.h > 0.0 && r.h.is_finite()) {
                let w_bad = !(r.w > 0.0 && r.w.is_finite());
                return Err((
                    vec![VARIABLES[3 + 2 * i + usize::from(!w_bad)]],
                    DesignError::Geometry(format!(
                        "{g} section {} x {} must be positive",
                        r.w, r.h
                    )),
                ));
            }
        }
        if self.link.w / 2.0 + self.b_short.w / 2.0 > self.c_b {
            return Err((vec!["link.w", "b_short.w", "c_b"], DesignError::Geometry(format!(
                "links 1/3 collide with B's short sides: link.w/2 + b_short.w/2 = {:.4} m > c_b = {:.4} m",
                self.link.w / 2.0 + self.b_short.w / 2.0,
                self.c_b
            ))));
        }
        if self.a_cross.w / 2.0 >= self.r2 - self.b_long.w / 2.0 {
            return Err((vec!["a_cross.w", "r2", "b_long.w"], DesignError::Geometry(format!(
                "A's crossbar (half width a_cross.w/2 = {:.4} m) does not fit inside B's ring (inner half width r2 - b_long.w/2 = {:.4} m)",
                self.a_cross.w / 2.0,
                self.r2 - self.b_long.w / 2.0
            ))));
        }
        if self.l_ab <= self.a_cross.h / 2.0 + self.link.h {
            return Err((
                vec!["l_ab", "a_cross.h", "link.h"],
                DesignError::Geometry(format!(
                    "l_ab = {:.4} m is too short to clear the crossbar: it must exceed a_cross.h/2 + link.h = {:.4} m",
                    self.l_ab,
                    self.a_cross.h / 2.0 + self.link.h
                )),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every key `keys` names, with the study's spelling, reaches its own field through
    /// `key_mut` (each field set to a distinct value); other keys reach none.
    #[test]
    fn support_table_keys_reach_their_fields() {
        let mut d = Drives {
            torsion_nm_per_rad: Some(1.0),
            bearing_moment_nm_per_rad: Some(2.0),
        };
        let names: Vec<&str> = d.keys().iter().map(|k| k.0).collect();
        assert_eq!(
            names,
            [
                "drives.torsion_nm_per_rad",
                "drives.bearing_moment_nm_per_rad"
            ]
        );
        for (k, v) in d.keys() {
            assert_eq!(*d.key_mut(k).unwrap(), v);
        }
        assert!(d.key_mut("joints.spherical_n_per_m").is_none());
        let mut j = Joints {
            revolute_moment_nm_per_rad: Some(1.0),
            revolute_radial_n_per_m: Some(2.0),
            revolute_axial_n_per_m: Some(3.0),
            spherical_n_per_m: Some(4.0),
            platform_moment_nm_per_rad: Some(5.0),
        };
        assert_eq!(j.keys().len(), 5);
        for (n, (k, v)) in j.keys().into_iter().enumerate() {
            assert_eq!(v, Some(n as f64 + 1.0), "{k} out of the documented order");
            assert_eq!(*j.key_mut(k).unwrap(), v);
            assert!(k.starts_with("joints."));
        }
        assert!(j.key_mut("joints.nothing").is_none());
    }

    /// Self-consistency: every study key resolves to its own field, distinct from the others,
    /// and setting through the field is setting through the key; a slip in a key is refused.
    #[test]
    fn fields_resolve_every_variable_and_only_those() {
        let mut seen = Vec::new();
        for (n, k) in VARIABLES.iter().enumerate() {
            let f = Field::of(k).unwrap();
            assert!(!seen.contains(&f), "{k} resolves to another key's field");
            seen.push(f);
            let (mut a, mut b) = (Design::default(), Design::default());
            let v = 0.5 + n as f64;
            a.set(k, v).unwrap();
            b.set_field(f, v);
            assert_eq!(a, b, "{k}");
            assert_eq!(b.get(k).unwrap(), v);
            assert_eq!(b.field(f), v);
        }
        for bad in ["r3", "a_arm", "a_arm.d", "arm.w", "a_arm.w.h", ""] {
            assert!(Field::of(bad).is_err(), "{bad:?} accepted");
        }
    }

    /// docs/model.md Sect. 5: beams 13.648 kg (A 7.887, B 3.179, links 2.582), total 22.318 kg.
    #[test]
    fn table1_masses_model_md_sect4() {
        let d = Design::default();
        let (a, b, l) = d.beam_masses();
        assert!((a - 7.887).abs() < 5e-4, "{a}");
        assert!((b - 3.179).abs() < 5e-4, "{b}");
        assert!((l - 2.582).abs() < 5e-4, "{l}");
        assert!((a + b + l - 13.648).abs() < 5e-4);
        assert!((d.mass() - 22.318).abs() < 5e-4);
        d.check_geometry().unwrap();
    }

    #[test]
    fn mass_gradient_matches_finite_differences() {
        let d = Design::default();
        let g = d.mass_gradient(&VARIABLES).unwrap();
        for (i, k) in VARIABLES.iter().enumerate() {
            let h = 1e-6;
            let mut p = d.clone();
            p.set(k, d.get(k).unwrap() + h).unwrap();
            let mut m = d.clone();
            m.set(k, d.get(k).unwrap() - h).unwrap();
            let fd = (p.mass() - m.mass()) / (2.0 * h);
            assert!(
                (fd - g[i]).abs() <= 1e-6 * g[i].abs().max(1.0),
                "{k}: {fd} vs {}",
                g[i]
            );
        }
    }

    /// Self-consistency: the analytic Hessian against central differences of the analytic
    /// gradient (which is itself checked against differences of the mass above).
    #[test]
    fn mass_hessian_matches_differences_of_the_gradient() {
        let d = Design::default();
        let h = d.mass_hessian(&VARIABLES).unwrap();
        let k = VARIABLES.len();
        let mut nonzero = 0;
        for (j, key) in VARIABLES.iter().enumerate() {
            let s = 1e-5;
            let mut p = d.clone();
            p.set(key, d.get(key).unwrap() + s).unwrap();
            let mut m = d.clone();
            m.set(key, d.get(key).unwrap() - s).unwrap();
            let gp = p.mass_gradient(&VARIABLES).unwrap();
            let gm = m.mass_gradient(&VARIABLES).unwrap();
            for i in 0..k {
                let fd = (gp[i] - gm[i]) / (2.0 * s);
                assert!(
                    (fd - h[i * k + j]).abs() <= 1e-6 * h[i * k + j].abs().max(1.0),
                    "{} {}: {fd} vs {}",
                    VARIABLES[i],
                    key,
                    h[i * k + j]
                );
                assert_eq!(h[i * k + j], h[j * k + i]);
                if h[i * k + j] != 0.0 {
                    nonzero += 1;
                }
            }
        }
        // 7 groups: w-h pairs (14 entries) and the 5 length-dependent groups' w, h with
        // their length (20 entries).
        assert_eq!(nonzero, 34);
    }

    /// Self-consistency: a random design breaks a rule of `geometry_rules` exactly when
    /// `check_geometry` refuses it (sizes kept positive).
    #[test]
    fn geometry_rules_agree_with_the_check() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let base = Design::default();
        let mut refused = 0;
        for _ in 0..2000 {
            let mut d = base.clone();
            for k in VARIABLES {
                let v = base.get(k).unwrap() * rng.random_range(0.3..3.0);
                d.set(k, v).unwrap();
            }
            let broken = d.geometry_rules().iter().any(|(_, terms, upper)| {
                terms
                    .iter()
                    .map(|(k, a)| a * d.get(k).unwrap_or(if *k == "c_b" { d.c_b } else { 0.0 }))
                    .sum::<f64>()
                    > *upper
            });
            assert_eq!(broken, d.check_geometry().is_err());
            refused += usize::from(broken);
        }
        assert!(refused > 100 && refused < 1900, "{refused}");
    }

    #[test]
    fn get_set_roundtrip_and_unknown_keys() {
        let mut d = Design::default();
        for (i, k) in VARIABLES.iter().enumerate() {
            d.set(k, 0.01 + i as f64 * 1e-3).unwrap();
            assert_eq!(d.get(k).unwrap(), 0.01 + i as f64 * 1e-3);
        }
        assert!(d.get("a_arm.x").is_err());
        assert!(d.set("nope", 1.0).is_err());
    }
}

/// Table 1 with every joint and drive compliant (a spring coordinate in every direction a
/// key can make one), for the tests that must cover the spring paths of assembly and solve.
#[cfg(test)]
pub(crate) fn compliant_test_design() -> Design {
    Design {
        joints: Some(Joints {
            revolute_moment_nm_per_rad: Some(1.0e5),
            revolute_radial_n_per_m: Some(2.0e8),
            revolute_axial_n_per_m: Some(1.0e8),
            spherical_n_per_m: Some(5.0e8),
            platform_moment_nm_per_rad: Some(2.0e5),
        }),
        drives: Some(Drives {
            torsion_nm_per_rad: Some(3.0e5),
            bearing_moment_nm_per_rad: Some(1.0e6),
        }),
        ..Design::default()
    }
}
