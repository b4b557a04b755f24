//! The numeric buffers of the fast solver: the envelope values of K, M and their factor,
//! the Krylov basis and its M-images, the locked pairs, the Rayleigh-Ritz matrices. Reused
//! across solves (no allocation in steady state); every solve writes what it reads, so reused
//! buffers give the bits of fresh ones.

use super::symbolic::Symbolic;
use super::FastOptions;

/// Preallocated buffers; reused across solves (no allocation in steady state).
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    pub(super) n: usize,
    /// Krylov dimension of a round (from the current call's wanted count).
    pub(super) cap: usize,
    /// Columns allocated for it (at least `cap`).
    pub(super) cap_alloc: usize,
    /// Lock slots allocated (capacity only).
    pub(super) lcap: usize,
    pub(super) kenv: Vec<f64>,
    pub(super) menv: Vec<f64>,
    pub(super) kval: Vec<f64>,
    pub(super) mval: Vec<f64>,
    pub(super) csr: bool,
    pub(super) lenv: Vec<f64>,
    pub(super) senv: Vec<f64>,
    pub(super) dinv: Vec<f64>,
    pub(super) dinv2: Vec<f64>,
    pub(super) q: Vec<f64>,
    pub(super) p: Vec<f64>,
    pub(super) w: Vec<f64>,
    pub(super) pw: Vec<f64>,
    pub(super) start: Vec<f64>,
    pub(super) alpha: Vec<f64>,
    pub(super) beta: Vec<f64>,
    pub(super) td: Vec<f64>,
    pub(super) te: Vec<f64>,
    pub(super) zrow: Vec<f64>,
    pub(super) zfull: Vec<f64>,
    pub(super) idx: Vec<usize>,
    pub(super) ly: Vec<f64>,
    pub(super) lmy: Vec<f64>,
    pub(super) lky: Vec<f64>,
    pub(super) lval: Vec<f64>,
    pub(super) lres: Vec<f64>,
    pub(super) lest: Vec<f64>,
    pub(super) tmp: Vec<f64>,
    pub(super) coef: Vec<f64>,
    pub(super) sg: Vec<f64>,
    pub(super) sb: Vec<f64>,
    pub(super) sv: Vec<f64>,
    pub(super) sw: Vec<f64>,
    /// Static solves ([`super::FastSolver::solve_static_prepared`]): the Cholesky factor of
    /// K, its pivot inverses, a permuted right-hand side (allocated on first use).
    pub(super) sfac: Vec<f64>,
    pub(super) sdinv: Vec<f64>,
    pub(super) sx: Vec<f64>,
    pub(super) hint: usize,
    pub(super) rng: u64,
    /// Operator of the Lanczos run: 0 for `K^-1 M` (Cholesky in `lenv`), `sigma > 0` for
    /// `-(K - sigma M)^-1 M` (LDLt in `lenv`, negated pivot inverses in `dinv`).
    pub(super) shift: f64,
    /// The batched shifted solve's buffers ([`super::batch`]; allocated on first use).
    pub(super) lanes: super::batch::LaneBuffers,
}

impl Workspace {
    /// Buffers for `sym` and up to `nev` wanted pairs.
    pub fn new(sym: &Symbolic, nev: usize, opts: &FastOptions) -> Workspace {
        let mut ws = Workspace::default();
        ws.ensure(sym, nev, opts);
        ws
    }

    pub(super) fn ensure(&mut self, sym: &Symbolic, want: usize, opts: &FastOptions) {
        let n = sym.n;
        let cap_auto = if opts.max_krylov > 0 {
            opts.max_krylov
        } else {
            (3 * want).max(want + 24)
        };
        let cap = cap_auto.min(n).max(1);
        let lcap = (want + 8).min(n).max(want.min(n));
        // `cap` bounds the Krylov dimension of a round, so it is set from this call alone
        // (buffers left larger by an earlier, bigger solve must not change the results)
        if self.n == n
            && self.cap_alloc >= cap
            && self.lcap >= lcap
            && self.kenv.len() == sym.env.len()
            && self.kval.len() == sym.kc.nnz()
            && self.mval.len() == sym.mc.nnz()
        {
            self.cap = cap;
            return;
        }
        let cap_alloc = if self.n == n {
            cap.max(self.cap_alloc)
        } else {
            cap
        };
        let lcap = if self.n == n {
            lcap.max(self.lcap)
        } else {
            lcap
        };
        let e = sym.env.len();
        self.n = n;
        self.cap = cap;
        self.cap_alloc = cap_alloc;
        self.lcap = lcap;
        let cap = cap_alloc;
        self.kenv = vec![0.0; e];
        self.menv = vec![0.0; e];
        self.kval = vec![0.0; sym.kc.nnz()];
        self.mval = vec![0.0; sym.mc.nnz()];
        self.lenv = vec![0.0; e];
        self.senv = vec![0.0; e];
        self.dinv = vec![0.0; n];
        self.dinv2 = vec![0.0; n];
        self.q = vec![0.0; n * cap];
        self.p = vec![0.0; n * cap];
        self.w = vec![0.0; n];
        self.pw = vec![0.0; n];
        self.start = vec![0.0; n];
        self.alpha = vec![0.0; cap];
        self.beta = vec![0.0; cap];
        self.td = vec![0.0; cap];
        self.te = vec![0.0; cap];
        self.zrow = vec![0.0; cap];
        self.zfull = vec![0.0; cap * cap];
        self.idx = vec![0; cap.max(lcap)];
        self.ly = vec![0.0; n * lcap];
        self.lmy = vec![0.0; n * lcap];
        self.lky = vec![0.0; n * lcap];
        self.lval = vec![0.0; lcap];
        self.lres = vec![0.0; lcap];
        self.lest = vec![0.0; lcap];
        self.tmp = vec![0.0; n * lcap];
        self.coef = vec![0.0; cap.max(lcap)];
        self.sg = vec![0.0; lcap * lcap];
        self.sb = vec![0.0; lcap * lcap];
        self.sv = vec![0.0; lcap * lcap];
        self.sw = vec![0.0; lcap];
    }

    pub(super) fn random_fill(&mut self) {
        for v in self.start.iter_mut() {
            self.rng = self.rng.wrapping_add(0x9E3779B97F4A7C15);
            let mut z = self.rng;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
            z ^= z >> 31;
            *v = (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
    }
}

pub(super) fn grow_lock(ws: &mut Workspace, want: usize) {
    let n = ws.n;
    let lcap = (want + 4).min(n);
    if lcap <= ws.lcap {
        return;
    }
    ws.ly.resize(n * lcap, 0.0);
    ws.lmy.resize(n * lcap, 0.0);
    ws.lky.resize(n * lcap, 0.0);
    ws.tmp.resize(n * lcap, 0.0);
    ws.lval.resize(lcap, 0.0);
    ws.lres.resize(lcap, 0.0);
    ws.lest.resize(lcap, 0.0);
    let c = ws.cap_alloc.max(lcap);
    ws.idx.resize(c, 0);
    ws.coef.resize(c, 0.0);
    ws.sg.resize(lcap * lcap, 0.0);
    ws.sb.resize(lcap * lcap, 0.0);
    ws.sv.resize(lcap * lcap, 0.0);
    ws.sw.resize(lcap, 0.0);
    ws.lcap = lcap;
}

pub(super) fn move_col(buf: &mut [f64], n: usize, from: usize, to: usize) {
    buf.copy_within(from * n..(from + 1) * n, to * n);
}
