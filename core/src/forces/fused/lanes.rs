//! The `hertz_history` contact law (SPEC §M9, LIGGGHTS `model hertz
//! tangential history`; physics in [`crate::contact::hertz_mindlin_liggghts`]
//! and [`crate::contact::cundall_strack_1979`]) written on plain numbers,
//! for the fused stage ([`crate::forces::fused`]), several contacts at once.
//!
//! [`core`] is one contact after its geometry; [`pair`] adds a pair's
//! geometry. Both are branch-free (the Coulomb cap is a select), so a loop
//! of them over N independent contacts ([`run_lanes`]) compiles to
//! SIMD code: each lane performs the same IEEE operations in the same
//! order as the scalar call, hence the same bits (no fused multiply–add is
//! enabled). The SIMD width is picked at run time (AVX-512, AVX2, or the
//! baseline's SSE2); the results do not depend on it.
//!
//! Why lanes: a touching contact's critical path is a chain of three square
//! roots and a division (|d|, √(R*h), √(m*√(R*h)), 1/|d|) of about 70
//! cycles of latency; one contact at a time leaves the divider idle most of
//! that time. Eight contacts share one chain.

/// Contacts per batch of the passes (`fused::Batch`,
/// `fused::WallBatch`): two to eight registers a row at the CPU's width,
/// so that the law's chains of square roots and divisions (see above) of
/// more contacts overlap; wider batches gain nothing more.
pub(crate) const LP: usize = 16;

/// Constants of the law for one pair of materials and the evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Consts {
    /// Time since the last evaluation, by which the spring advances, s.
    pub advance: f64,
    /// Tangential terms on (μ > 0 for these contacts).
    pub friction: bool,
    /// LIGGGHTS `limitForce`: total normal force ≥ 0.
    pub limit: bool,
    /// μ of these contacts.
    pub mu: f64,
    /// Write the ledger's rows of each lane ([`Ledger`]).
    pub ledger: bool,
    /// cdt rolling coefficient μr of these contacts ([`cdt`]; 0: off).
    pub mu_r: f64,
}

/// What the energy ledger needs of each lane of a batch
/// (`forces::WorkChunk`): the damping force on i (normal and tangential),
/// the rest of the tangential force (the spring), the normal and the
/// levers, in single precision, and the power of both forces at the lane's
/// velocities. Written only with [`Consts::ledger`].
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub(crate) struct Ledger<const N: usize> {
    pub damping: [[f32; N]; 3],
    pub spring: [[f32; N]; 3],
    pub normal: [[f32; N]; 3],
    pub lever_i: [f32; N],
    pub lever_j: [f32; N],
    /// The cdt torque on i (−on j; zero without rolling resistance).
    pub rolling: [[f32; N]; 3],
    pub power_damping: [f64; N],
    pub power_spring: [f64; N],
    pub power_rolling: [f64; N],
}

impl<const N: usize> Default for Ledger<N> {
    fn default() -> Self {
        let (row, rows) = ([0.0; N], [[0.0; N]; 3]);
        Ledger {
            damping: rows,
            spring: rows,
            normal: rows,
            lever_i: row,
            lever_j: row,
            rolling: [[0.0; N]; 3],
            power_damping: [0.0; N],
            power_spring: [0.0; N],
            power_rolling: [0.0; N],
        }
    }
}

impl<const N: usize> Ledger<N> {
    /// Lane `l`'s rows from its trial `t` (normal and levers; R'_j 0 for a
    /// wall), result `o`, relative velocity `vrel` = v_i − v_j and `spin` =
    /// R'_i ω_i + R'_j ω_j. A force F on i at the contact (−F on j) has the
    /// power F · (v_i − v_j) − (n̂ × F) · spin = F · (vrel − spin × n̂): its
    /// torques' included.
    #[inline(always)]
    fn put(&mut self, l: usize, t: &Trial, o: &Out, vrel: [f64; 3], spin: [f64; 3]) {
        let (n, li, lj) = (t.n, t.li, t.lj);
        let td = o.tangential_damping;
        // (Arrays written out: the lanes' loop compiles to SIMD code.)
        let f = o.tangential;
        let spring = [f[0] - td[0], f[1] - td[1], f[2] - td[2]];
        let d = o.damping;
        let damping = [d * n[0] + td[0], d * n[1] + td[1], d * n[2] + td[2]];
        let w = cross(spin, n);
        let rel = [vrel[0] - w[0], vrel[1] - w[1], vrel[2] - w[2]];
        for q in 0..3 {
            self.damping[q][l] = damping[q] as f32;
            self.spring[q][l] = spring[q] as f32;
            self.normal[q][l] = n[q] as f32;
        }
        self.lever_i[l] = li as f32;
        self.lever_j[l] = lj as f32;
        self.power_damping[l] = dot(damping, rel);
        self.power_spring[l] = dot(spring, rel);
    }

    /// Lane `l`'s rolling row: the cdt torque τ on i (−τ on j) and its
    /// power τ · (ω_i − ω_j), `spin` = ω_i − ω_j (ω_i on a wall).
    #[inline(always)]
    fn put_rolling(&mut self, l: usize, torque: [f64; 3], spin: [f64; 3]) {
        for q in 0..3 {
            self.rolling[q][l] = torque[q] as f32;
        }
        self.power_rolling[l] = dot(torque, spin);
    }
}

/// One contact's result.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Out {
    pub elastic: f64,
    pub damping: f64,
    /// Tangential force on i (spring, capped, plus damping), N.
    pub tangential: [f64; 3],
    pub tangential_damping: [f64; 3],
    /// New spring displacement ξ, m.
    pub history: [f64; 3],
    /// Whether the spring sticks (else it slides, or there is no friction).
    pub sticks: bool,
    /// n̂ × F^t.
    pub cross: [f64; 3],
    /// Elastic energy (2/5) k_n h², J.
    pub energy: f64,
    /// cdt rolling torque on i (−on j), N m: zero unless μr > 0 ([`cdt`]).
    pub rolling: [f64; 3],
}

#[inline(always)]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The cdt rolling torque on i ([`crate::contact::rolling_cdt_ai_2011`],
/// LIGGGHTS `rolling_friction cdt`): τ = −μr F^el R* ω̂ with ω = `spin` =
/// ω_i − ω_j (ω_i on a wall), F^el = k_n h the elastic normal force and
/// R* = `lever` (R_i on a wall), its normal part removed; zero where ω = 0
/// (a select, so that the lanes' loop compiles to SIMD code).
#[inline(always)]
pub(crate) fn cdt(mu_r: f64, elastic: f64, lever: f64, spin: [f64; 3], n: [f64; 3]) -> [f64; 3] {
    let w = dot(spin, spin).sqrt();
    let k = -mu_r * elastic * lever / w;
    let t = [spin[0] * k, spin[1] * k, spin[2] * k];
    let tn = dot(t, n);
    let turns = w > 0.0;
    [
        if turns { t[0] - tn * n[0] } else { 0.0 },
        if turns { t[1] - tn * n[1] } else { 0.0 },
        if turns { t[2] - tn * n[2] } else { 0.0 },
    ]
}

/// ω_i − ω_j.
#[inline(always)]
fn minus(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The tangential spring of [`core_trial`], before the Coulomb cap is
/// applied: projected ξ, its force −k_t ξ, the damping −γ_t v_t, the cap
/// μ|F^n| and |F^t|², and whether it slides (|F^t| > cap).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Spring {
    xi: [f64; 3],
    f: [f64; 3],
    td: [f64; 3],
    cap: f64,
    f2: f64,
    pub slides: bool,
}

/// A contact's relative motion and its spring: `vrel` = v_i − v_j, `spin`
/// = R'_i ω_i + R'_j ω_j, `hist` the spring ξ of the last evaluation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Motion {
    pub vrel: [f64; 3],
    pub spin: [f64; 3],
    pub hist: [f64; 3],
}

/// One contact of overlap `h` > 0 along the unit normal `n` (from j or the
/// wall to i), of reduced radius and mass `r_star`, `m_star`, moving as
/// `mo`; `law` = (k_n/a, c_n, k_t/a, c_t) of the material pair (see
/// `fused::PairLaw`).
///
/// F^n = k_n h − γ_n v_n, k_n = (4/3)E* a, a = √(R* h), γ_n = c_n √(m* a);
/// ξ ← ξ + v_t Δt projected on the tangent plane, F^t = −k_t ξ with
/// k_t = 8G* a, capped at μ|F^n| (then ξ = −F^t/k_t, sliding), else
/// F^t − γ_t v_t with γ_t = c_t √(m* a).
///
/// [`core_trial`], then [`core_finish`] with [`slide_ratio`].
#[inline(always)]
pub(crate) fn core(n: [f64; 3], h: f64, r_star: f64, m_star: f64, mo: &Motion, law: [f64; 4], c: &Consts) -> Out {
    let (a, s) = roots(h, r_star, m_star);
    let (o, sp) = core_trial(n, h, a, s, mo, law, c);
    core_finish(o, n, &sp, slide_ratio(&sp), c)
}

/// The law's two square roots: a = √(R* h) and s = √(m* a), by which
/// k_n, k_t and γ_n, γ_t scale ([`core`]).
#[inline(always)]
fn roots(h: f64, r_star: f64, m_star: f64) -> (f64, f64) {
    let a = (r_star * h).sqrt();
    (a, (m_star * a).sqrt())
}

/// [`core`] up to the Coulomb test, given its [`roots`] `a` and `s`: the
/// normal force and the energy in the result (its tangential parts still
/// zero), and the trial spring.
#[inline(always)]
pub(crate) fn core_trial(n: [f64; 3], h: f64, a: f64, s: f64, mo: &Motion, law: [f64; 4], c: &Consts) -> (Out, Spring) {
    let [kn, cn, kt, ct] = law;
    let Motion { vrel, spin, hist } = *mo;
    let vn = dot(vrel, n);
    let elastic = kn * a * h;
    let d0 = -(cn * s) * vn;
    let damping = if c.limit && elastic + d0 < 0.0 { -elastic } else { d0 };
    let o = Out {
        elastic,
        damping,
        energy: 0.4 * elastic * h,
        ..Default::default()
    };
    let mut sp = Spring::default();
    if c.friction {
        let w = cross(spin, n);
        let rel = [vrel[0] - w[0], vrel[1] - w[1], vrel[2] - w[2]];
        let rn = dot(rel, n);
        let slip = [rel[0] - rn * n[0], rel[1] - rn * n[1], rel[2] - rn * n[2]];
        let xa = [
            hist[0] + slip[0] * c.advance,
            hist[1] + slip[1] * c.advance,
            hist[2] + slip[2] * c.advance,
        ];
        let xn = dot(xa, n);
        sp.xi = [xa[0] - xn * n[0], xa[1] - xn * n[1], xa[2] - xn * n[2]];
        let k = -(kt * a);
        sp.f = [k * sp.xi[0], k * sp.xi[1], k * sp.xi[2]];
        sp.cap = c.mu * (elastic + damping).abs();
        sp.f2 = dot(sp.f, sp.f);
        sp.slides = sp.f2 > sp.cap * sp.cap;
        let g = -(ct * s);
        sp.td = [g * slip[0], g * slip[1], g * slip[2]];
    }
    (o, sp)
}

/// The factor μ|F^n| / |F^t| by which a sliding spring and its force are
/// scaled back to the cap (a square root and a division: used only where
/// the spring slides).
#[inline(always)]
pub(crate) fn slide_ratio(s: &Spring) -> f64 {
    s.cap / s.f2.sqrt()
}

/// [`core`] after the Coulomb test: the tangential force, spring and
/// state, and n̂ × F^t; `ratio` is [`slide_ratio`] where the spring slides
/// and is not read where it sticks.
#[inline(always)]
pub(crate) fn core_finish(mut o: Out, n: [f64; 3], sp: &Spring, ratio: f64, c: &Consts) -> Out {
    if c.friction {
        let slides = sp.slides;
        for q in 0..3 {
            o.history[q] = if slides { sp.xi[q] * ratio } else { sp.xi[q] };
            o.tangential[q] = if slides { sp.f[q] * ratio } else { sp.f[q] + sp.td[q] };
            o.tangential_damping[q] = if slides { 0.0 } else { sp.td[q] };
        }
        o.sticks = !slides;
    }
    o.cross = cross(n, o.tangential);
    o
}

/// A pair's inputs to the law (a lane of [`Lanes`]): `d` = x_i − x_j, the
/// radii, masses, v_i − v_j, the spins, the spring ξ of the last
/// evaluation and the law's constants.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PairInputs {
    pub d: [f64; 3],
    pub ri: f64,
    pub rj: f64,
    pub mi: f64,
    pub mj: f64,
    pub vrel: [f64; 3],
    pub wi: [f64; 3],
    pub wj: [f64; 3],
    pub hist: [f64; 3],
    pub law: [f64; 4],
}

/// A touching pair's geometry and [`core`]: |d|² = `dist2` < (R_i +
/// R_j)². Returns the normal, the overlap, the levers R'_i = R_i − h/2 and
/// R'_j, and the law's result (with μr > 0, its cdt torque).
#[inline(always)]
pub(crate) fn pair(p: &PairInputs, dist2: f64, c: &Consts) -> ([f64; 3], f64, f64, f64, Out) {
    let r_star = reduced(p.ri, p.rj);
    let g = Geometry::of(dist2, p.ri + p.rj, r_star, reduced(p.mi, p.mj));
    let t = pair_trial(p, &g, c);
    let mut o = t.finish(c);
    if c.mu_r > 0.0 {
        o.rolling = cdt(c.mu_r, o.elastic, r_star, minus(p.wi, p.wj), t.n);
    }
    (t.n, t.h, t.li, t.lj, o)
}

/// A particle–wall contact one at a time, as a lane of
/// [`Lanes::for_walls`] computes it: `p.d` the unit normal n̂ from the wall
/// to the particle, `h` the overlap (the wall's geometry is done), R* =
/// R_i, m* = m_i, lever R' = R_i − h/2 and spin R' ω_i (the fields of body
/// j unread). Returns the lever and the law's result (with μr > 0, its cdt
/// torque, lever R_i).
#[inline(always)]
pub(crate) fn wall(p: &PairInputs, h: f64, c: &Consts) -> (f64, Out) {
    let (n, r, w) = (p.d, p.ri, p.wi);
    let li = r - 0.5 * h;
    let mo = Motion {
        vrel: p.vrel,
        spin: [li * w[0], li * w[1], li * w[2]],
        hist: p.hist,
    };
    let mut o = core(n, h, r, p.mi, &mo, p.law, c);
    if c.mu_r > 0.0 {
        o.rolling = cdt(c.mu_r, o.elastic, r, w, n);
    }
    (li, o)
}

/// The reduced value a b / (a + b) of two radii (R* = R_i R_j / (R_i +
/// R_j)) or two masses (m*), as the law takes them
/// (`contact::hertz_mindlin_liggghts`).
#[inline(always)]
pub(crate) fn reduced(a: f64, b: f64) -> f64 {
    a * b / (a + b)
}

/// [`pair`] up to the Coulomb test ([`core_trial`]).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Trial {
    n: [f64; 3],
    h: f64,
    li: f64,
    lj: f64,
    o: Out,
    spring: Spring,
}

impl Trial {
    /// [`core_finish`] with the slide ratio taken (the scalar call).
    #[inline(always)]
    fn finish(&self, c: &Consts) -> Out {
        core_finish(self.o, self.n, &self.spring, slide_ratio(&self.spring), c)
    }
}

/// A touching pair's distance |d|, its inverse, the overlap h and the
/// law's [`roots`]: every square root and division of [`pair`],
/// taken for all the lanes of a batch before the rest
/// ([`Lanes::geometry`]), so that the lanes' chains of them overlap.
#[derive(Debug, Clone, Copy)]
struct Geometry {
    inv: f64,
    h: f64,
    a: f64,
    s: f64,
}

impl Geometry {
    /// From |d|² = `dist2`, R_i + R_j = `reach`, R* and m*.
    #[inline(always)]
    fn of(dist2: f64, reach: f64, r_star: f64, m_star: f64) -> Self {
        let dist = dist2.sqrt();
        let h = reach - dist;
        let (a, s) = roots(h, r_star, m_star);
        Geometry {
            inv: 1.0 / dist,
            h,
            a,
            s,
        }
    }
}

/// [`pair`] before [`core_finish`], given its [`Geometry`].
#[inline(always)]
fn pair_trial(p: &PairInputs, g: &Geometry, c: &Consts) -> Trial {
    let (inv, h, d, wi, wj) = (g.inv, g.h, p.d, p.wi, p.wj);
    let n = [d[0] * inv, d[1] * inv, d[2] * inv];
    let (li, lj) = (p.ri - 0.5 * h, p.rj - 0.5 * h);
    let spin = [
        li * wi[0] + lj * wj[0],
        li * wi[1] + lj * wj[1],
        li * wi[2] + lj * wj[2],
    ];
    let mo = Motion {
        vrel: p.vrel,
        spin,
        hist: p.hist,
    };
    let (o, spring) = core_trial(n, h, g.a, g.s, &mo, p.law, c);
    Trial {
        n,
        h,
        li,
        lj,
        o,
        spring,
    }
}

/// A batch of up to N touching contacts ([`LP`] in the passes), structure
/// of arrays: pairs, or particle–wall contacts ([`Self::for_walls`], the
/// wall a body j of no size, mass or spin). 64-byte aligned, and every
/// row of eight numbers a multiple of 64 bytes from its start (the flags
/// after them, then the ledger's rows and the trials' scratch), so that
/// each 512-bit load or store of a row stays within one cache line
/// (`row_offsets` checks it).
#[derive(Debug, Clone)]
#[repr(C, align(64))]
pub(crate) struct Lanes<const N: usize = LP> {
    /// Pairs: d = x_i − x_j; walls: n̂.
    pub d: [[f64; N]; 3],
    pub ri: [f64; N],
    pub rj: [f64; N],
    pub mi: [f64; N],
    pub mj: [f64; N],
    /// R* and m* of each lane ([`reduced`]): [`run_lanes`] takes them from
    /// the radii and masses, unless `one_size` holds.
    pub r_star: [f64; N],
    pub m_star: [f64; N],
    pub vrel: [[f64; N]; 3],
    pub wi: [[f64; N]; 3],
    pub wj: [[f64; N]; 3],
    pub hist: [[f64; N]; 3],
    pub law: [[f64; N]; 4],
    // Results.
    /// Total force on i (−on j), N.
    pub force: [[f64; N]; 3],
    /// Torques on i and j, N m.
    pub torque_i: [[f64; N]; 3],
    pub torque_j: [[f64; N]; 3],
    pub history: [[f64; N]; 3],
    pub energy: [f64; N],
    /// Overlap h, m (its ratio to the smaller radius is taken only where
    /// it can be the largest so far: see `fused::Tally::overlap`); an input
    /// too for walls.
    pub overlap: [f64; N],
    /// Normal force (elastic + damping), N.
    pub normal_load: [f64; N],
    pub sticks: [bool; N],
    /// Particle–wall contacts: `d` holds the unit normal n̂ from the wall to
    /// the particle and `overlap` the overlap h (the wall's geometry is
    /// done); R* = R_i and m* = m_i; R_j, m_j and ω_j stay zero.
    pub wall: bool,
    /// Every lane's radii, masses, R* and m* set once and kept
    /// ([`Self::set_one_size`]): the batch writes none of them.
    pub one_size: bool,
    /// The ledger's rows (with [`Consts::ledger`]).
    pub ledger: Ledger<N>,
    /// [`by_trials!`]'s scratch, kept from batch to batch (a fresh one is
    /// zeroed first: a 1.3 kB `memset` call a batch).
    trials: Trials<N>,
}

impl<const N: usize> Default for Lanes<N> {
    fn default() -> Self {
        let (row, rows) = ([0.0; N], [[0.0; N]; 3]);
        Lanes {
            wall: false,
            d: rows,
            ri: row,
            rj: row,
            mi: row,
            mj: row,
            r_star: row,
            m_star: row,
            one_size: false,
            vrel: rows,
            wi: rows,
            wj: rows,
            hist: rows,
            law: [row; 4],
            force: rows,
            torque_i: rows,
            torque_j: rows,
            history: rows,
            energy: row,
            overlap: row,
            normal_load: row,
            sticks: [false; N],
            ledger: Ledger::default(),
            trials: Trials::default(),
        }
    }
}

/// Lanes `m..` of every row take lane 0's value (nothing to do in a full
/// batch, whose walk over the rows is then skipped).
#[inline(always)]
fn copy_first<const N: usize>(rows: &mut [&mut [[f64; N]]], m: usize) {
    if m >= N {
        return;
    }
    for row in rows.iter_mut().flat_map(|r| r.iter_mut()) {
        let x = row[0];
        row[m..].fill(x);
    }
}

impl<const N: usize> Lanes<N> {
    /// A batch of particle–wall contacts (see [`Self::wall`]).
    pub(crate) fn for_walls() -> Self {
        Lanes {
            wall: true,
            ..Default::default()
        }
    }

    /// Every particle's radius `r` and mass `m` the same
    /// (`fused::one_size`): all lanes' radii and masses, and their R* and
    /// m*, set once.
    pub(crate) fn set_one_size(&mut self, r: f64, m: f64) {
        let (rj, mj) = if self.wall { (0.0, 0.0) } else { (r, m) };
        (self.ri, self.rj, self.mi, self.mj) = ([r; N], [rj; N], [m; N], [mj; N]);
        (self.r_star, self.m_star) = if self.wall {
            ([r; N], [m; N])
        } else {
            ([reduced(r, r); N], [reduced(m, m); N])
        };
        self.one_size = true;
    }

    /// Fills the lanes past the first `m` with lane 0's inputs: a valid
    /// touching pair, whose results are then ignored.
    #[inline(always)]
    pub(crate) fn pad(&mut self, m: usize) {
        use std::slice::from_mut as one;
        copy_first(
            &mut [
                &mut self.d,
                &mut self.vrel,
                &mut self.wi,
                &mut self.wj,
                &mut self.hist,
                &mut self.law,
                one(&mut self.ri),
                one(&mut self.rj),
                one(&mut self.mi),
                one(&mut self.mj),
                one(&mut self.overlap),
            ],
            m,
        );
    }

    /// Lane `l`'s inputs.
    #[inline(always)]
    fn inputs(&self, l: usize) -> PairInputs {
        let g3 = |v: &[[f64; N]; 3]| [v[0][l], v[1][l], v[2][l]];
        PairInputs {
            d: g3(&self.d),
            ri: self.ri[l],
            rj: self.rj[l],
            mi: self.mi[l],
            mj: self.mj[l],
            vrel: g3(&self.vrel),
            wi: g3(&self.wi),
            wj: g3(&self.wj),
            hist: g3(&self.hist),
            law: [self.law[0][l], self.law[1][l], self.law[2][l], self.law[3][l]],
        }
    }

    /// [`pair`] on lane `l`'s inputs.
    #[cfg(test)]
    fn pair_of(&self, l: usize, c: &Consts) -> ([f64; 3], f64, f64, f64, Out) {
        let p = self.inputs(l);
        pair(&p, dot(p.d, p.d), c)
    }

    /// [`wall`] on wall lane `l`'s inputs: the lever and the result.
    #[cfg(test)]
    fn wall_of(&self, l: usize, c: &Consts) -> (f64, Out) {
        wall(&self.inputs(l), self.overlap[l], c)
    }

    /// Every lane's [`Geometry`] into the scratch, in a loop of its own:
    /// its square roots and division are most of a lane's latency, and in
    /// one short loop the lanes' chains of them overlap (inside the whole
    /// trial's long body they did not).
    /// A wall's contact has its normal and overlap: 1/|d| = 1, which
    /// leaves n̂ = d (1/|d|) exact.
    #[inline(always)]
    fn geometry(&mut self) {
        if self.wall {
            for l in 0..N {
                let h = self.overlap[l];
                let (a, s) = roots(h, self.r_star[l], self.m_star[l]);
                self.trials.put_geometry(l, &Geometry { inv: 1.0, h, a, s });
            }
            return;
        }
        for l in 0..N {
            let d = [self.d[0][l], self.d[1][l], self.d[2][l]];
            let g = Geometry::of(dot(d, d), self.ri[l] + self.rj[l], self.r_star[l], self.m_star[l]);
            self.trials.put_geometry(l, &g);
        }
    }

    /// [`pair_trial`] on lane `l`'s inputs, its [`Geometry`] taken by
    /// [`Self::geometry`].
    #[inline(always)]
    fn trial_of(&self, l: usize, c: &Consts) -> Trial {
        pair_trial(&self.inputs(l), &self.trials.geometry(l), c)
    }
}

/// Lane `l`'s results from its trial and slide ratio (with `LEDGER`, its
/// ledger's rows too; with `ROLL`, the cdt torque in its torques).
#[inline(always)]
fn lane<const N: usize, const LEDGER: bool, const ROLL: bool>(
    b: &mut Lanes<N>,
    l: usize,
    t: &Trial,
    ratio: f64,
    c: &Consts,
) {
    let (n, li, lj) = (t.n, t.li, t.lj);
    let mut o = core_finish(t.o, n, &t.spring, ratio, c);
    let g3 = |v: &[[f64; N]; 3]| [v[0][l], v[1][l], v[2][l]];
    let (wi, wj) = (g3(&b.wi), g3(&b.wj));
    if ROLL {
        o.rolling = cdt(c.mu_r, o.elastic, b.r_star[l], minus(wi, wj), n);
    }
    if LEDGER {
        let spin = [
            li * wi[0] + lj * wj[0],
            li * wi[1] + lj * wj[1],
            li * wi[2] + lj * wj[2],
        ];
        b.ledger.put(l, t, &o, g3(&b.vrel), spin);
        if ROLL {
            b.ledger.put_rolling(l, o.rolling, minus(wi, wj));
        }
    }
    let fnorm = o.elastic + o.damping;
    for q in 0..3 {
        b.force[q][l] = fnorm * n[q] + o.tangential[q];
        if ROLL {
            b.torque_i[q][l] = -li * o.cross[q] + o.rolling[q];
            b.torque_j[q][l] = -lj * o.cross[q] - o.rolling[q];
        } else {
            b.torque_i[q][l] = -li * o.cross[q];
            b.torque_j[q][l] = -lj * o.cross[q];
        }
        b.history[q][l] = o.history[q];
    }
    b.normal_load[l] = fnorm;
    b.sticks[l] = o.sticks;
    b.energy[l] = o.energy;
    b.overlap[l] = t.h;
}

/// [`Trial`]s of N lanes, structure of arrays (so that a loop over the
/// lanes that writes or reads them compiles to SIMD code; an array of
/// `Trial`s does not).
#[derive(Debug, Clone)]
#[repr(C, align(64))]
struct Trials<const N: usize> {
    /// [`Geometry`], before the trials.
    inv: [f64; N],
    a: [f64; N],
    s: [f64; N],
    n: [[f64; N]; 3],
    h: [f64; N],
    li: [f64; N],
    lj: [f64; N],
    elastic: [f64; N],
    damping: [f64; N],
    energy: [f64; N],
    xi: [[f64; N]; 3],
    f: [[f64; N]; 3],
    td: [[f64; N]; 3],
    cap: [f64; N],
    f2: [f64; N],
    slides: [bool; N],
}

impl<const N: usize> Default for Trials<N> {
    fn default() -> Self {
        let (row, rows) = ([0.0; N], [[0.0; N]; 3]);
        Trials {
            inv: row,
            a: row,
            s: row,
            n: rows,
            h: row,
            li: row,
            lj: row,
            elastic: row,
            damping: row,
            energy: row,
            xi: rows,
            f: rows,
            td: rows,
            cap: row,
            f2: row,
            slides: [false; N],
        }
    }
}

impl<const N: usize> Trials<N> {
    /// Lane `l`'s [`Geometry`] (its overlap in `h`, which [`Self::put`]
    /// then writes again with the same value).
    #[inline(always)]
    fn put_geometry(&mut self, l: usize, g: &Geometry) {
        self.inv[l] = g.inv;
        self.h[l] = g.h;
        self.a[l] = g.a;
        self.s[l] = g.s;
    }

    #[inline(always)]
    fn geometry(&self, l: usize) -> Geometry {
        Geometry {
            inv: self.inv[l],
            h: self.h[l],
            a: self.a[l],
            s: self.s[l],
        }
    }

    #[inline(always)]
    fn put(&mut self, l: usize, t: &Trial) {
        for q in 0..3 {
            self.n[q][l] = t.n[q];
            self.xi[q][l] = t.spring.xi[q];
            self.f[q][l] = t.spring.f[q];
            self.td[q][l] = t.spring.td[q];
        }
        self.h[l] = t.h;
        self.li[l] = t.li;
        self.lj[l] = t.lj;
        self.elastic[l] = t.o.elastic;
        self.damping[l] = t.o.damping;
        self.energy[l] = t.o.energy;
        self.cap[l] = t.spring.cap;
        self.f2[l] = t.spring.f2;
        self.slides[l] = t.spring.slides;
    }

    #[inline(always)]
    fn get(&self, l: usize) -> Trial {
        let g3 = |v: &[[f64; N]; 3]| [v[0][l], v[1][l], v[2][l]];
        Trial {
            n: g3(&self.n),
            h: self.h[l],
            li: self.li[l],
            lj: self.lj[l],
            o: Out {
                elastic: self.elastic[l],
                damping: self.damping[l],
                energy: self.energy[l],
                ..Default::default()
            },
            spring: Spring {
                xi: g3(&self.xi),
                f: g3(&self.f),
                td: g3(&self.td),
                cap: self.cap[l],
                f2: self.f2[l],
                slides: self.slides[l],
            },
        }
    }
}

/// `$body` with `$c` a copy of the constants whose switches (`friction`,
/// `limit`) are literals, one copy of the body for each of their four
/// values: the lanes' loop then holds no test of them (else the compiler
/// keeps a select or a masked load of the terms they switch on each lane).
macro_rules! by_switches {
    ($c:expr, |$cc:ident| $body:expr) => {{
        let c0: &Consts = $c;
        let switched = |friction, limit| Consts { friction, limit, ..*c0 };
        match (c0.friction, c0.limit) {
            (true, true) => {
                let $cc = &switched(true, true);
                $body
            }
            (true, false) => {
                let $cc = &switched(true, false);
                $body
            }
            (false, true) => {
                let $cc = &switched(false, true);
                $body
            }
            (false, false) => {
                let $cc = &switched(false, false);
                $body
            }
        }
    }};
}

/// All `$n` lanes of `$b`, in two loops that compile to SIMD code: each
/// lane's trial (`$b.trial_of(l, $c)`), then `$finish($b, l, &trial,
/// ratio, $c)` with its slide ratio, whose square root and division are
/// taken only in a batch where some lane slides (rare once a bed has
/// settled). The same bits as [`core`] on each lane, since a lane that
/// sticks does not read the ratio. (A macro: as a generic function taking
/// closures, the loops would run one lane at a time.)
macro_rules! by_trials {
    ($b:expr, $n:expr, $c:expr, $finish:path) => {{
        $b.geometry();
        for l in 0..$n {
            let t = $b.trial_of(l, $c);
            $b.trials.put(l, &t);
        }
        let any = $b.trials.slides.iter().any(|&s| s);
        for l in 0..$n {
            let t = $b.trials.get(l);
            let ratio = if any { slide_ratio(&t.spring) } else { 1.0 };
            $finish($b, l, &t, ratio, $c);
        }
    }};
}

/// All N lanes, compiled for the caller's SIMD width (`by_trials!`); R*
/// and m* first, unless they are set ([`Lanes::one_size`]: then the
/// batch takes no division for them). A wall's lever R'_j in the ledger
/// is 0 (R_j − h/2 is not a lever).
#[inline(always)]
pub(crate) fn run_lanes<const N: usize>(b: &mut Lanes<N>, c: &Consts) {
    if !b.one_size && b.wall {
        (b.r_star, b.m_star) = (b.ri, b.mi);
    } else if !b.one_size {
        for l in 0..N {
            b.r_star[l] = reduced(b.ri[l], b.rj[l]);
            b.m_star[l] = reduced(b.mi[l], b.mj[l]);
        }
    }
    match (c.ledger, c.mu_r > 0.0) {
        (true, true) => by_switches!(c, |c| by_trials!(b, N, c, lane::<N, true, true>)),
        (true, false) => by_switches!(c, |c| by_trials!(b, N, c, lane::<N, true, false>)),
        (false, true) => by_switches!(c, |c| by_trials!(b, N, c, lane::<N, false, true>)),
        (false, false) => by_switches!(c, |c| by_trials!(b, N, c, lane::<N, false, false>)),
    }
    if b.wall && c.ledger {
        b.ledger.lever_j = [0.0; N];
    }
}

#[cfg(test)]
fn run_lanes_lp(b: &mut Lanes<LP>, c: &Consts) {
    run_lanes(b, c)
}

#[cfg(test)]
crate::simd::simd_versions! {
    /// [`run_lanes`] at each SIMD width this CPU has, for the tests of each
    /// width (the stage inlines it into `fused::rows_pass`, compiled at the
    /// CPU's width there).
    #[allow(dead_code)]
    fn run_pairs_lp, pair_versions_lp(b: &mut Lanes<LP>, c: &Consts) = run_lanes_lp;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every lane gives the bits of the scalar call, with every SIMD width
    /// this CPU has: in a batch where some lanes slide, and in one where
    /// all stick (which skips the slide ratio); without and with cdt
    /// rolling resistance.
    #[test]
    fn lanes_equal_the_scalar_law() {
        for mu_r in [0.0, 0.05] {
            for run in pair_versions_lp::all() {
                check_width(run, true, mu_r);
                check_width(run, false, mu_r);
            }
        }
    }

    /// The same for particle–wall lanes ([`Lanes::for_walls`]), with
    /// radii and masses per lane and set once.
    #[test]
    fn wall_lanes_equal_the_scalar_law() {
        for mu_r in [0.0, 0.05] {
            for run in pair_versions_lp::all() {
                check_wall_width(run, mu_r, false);
                check_wall_width(run, mu_r, true);
            }
        }
    }

    /// Every row of [`Lanes`] starts a multiple of 64 bytes from the
    /// batch's start, at the width the passes use.
    #[test]
    fn row_offsets() {
        use std::mem::offset_of;
        type L = Lanes<LP>;
        let rows = [
            ("d", offset_of!(L, d)),
            ("ri", offset_of!(L, ri)),
            ("rj", offset_of!(L, rj)),
            ("mi", offset_of!(L, mi)),
            ("mj", offset_of!(L, mj)),
            ("r_star", offset_of!(L, r_star)),
            ("m_star", offset_of!(L, m_star)),
            ("vrel", offset_of!(L, vrel)),
            ("wi", offset_of!(L, wi)),
            ("wj", offset_of!(L, wj)),
            ("hist", offset_of!(L, hist)),
            ("law", offset_of!(L, law)),
            ("force", offset_of!(L, force)),
            ("torque_i", offset_of!(L, torque_i)),
            ("torque_j", offset_of!(L, torque_j)),
            ("history", offset_of!(L, history)),
            ("energy", offset_of!(L, energy)),
            ("overlap", offset_of!(L, overlap)),
            ("normal_load", offset_of!(L, normal_load)),
            ("ledger", offset_of!(L, ledger)),
            ("trials", offset_of!(L, trials)),
        ];
        for (name, at) in rows {
            assert_eq!(at % 64, 0, "row {name} at byte {at}");
        }
    }

    /// The cdt torque of a lane, as the stage adds it: opposed to the roll
    /// (τ · ω < 0) where ω ≠ 0, zero (not NaN) where ω = 0, none without
    /// rolling resistance.
    fn check_rolling(o: &Out, spin: [f64; 3], mu_r: f64, l: usize) {
        let power = dot(o.rolling, spin);
        if mu_r > 0.0 && dot(spin, spin) > 0.0 {
            assert!(power < 0.0, "lane {l}: the cdt torque opposes the roll ({power})");
        } else {
            assert_eq!(o.rolling, [0.0; 3], "lane {l}");
        }
    }

    fn check_wall_width<const N: usize>(run: fn(&mut Lanes<N>, &Consts), mu_r: f64, one_size: bool) {
        // With the ledger's rows, compared with the scalar calls too.
        let c = Consts {
            advance: 1e-5,
            friction: true,
            limit: true,
            mu: 0.5,
            ledger: true,
            mu_r,
        };
        {
            let mut b = Lanes::<N>::for_walls();
            if one_size {
                b.set_one_size(1e-3, 1.2e-5);
            }
            for l in 0..N {
                // Over the range of eight lanes for any N.
                let x = l as f64 * (8.0 / N as f64);
                let t = 0.3 * x;
                b.d[0][l] = t.cos();
                b.d[1][l] = t.sin();
                b.overlap[l] = 1e-5 * (1.0 + x);
                if !one_size {
                    b.ri[l] = 1e-3 * (1.0 + 0.01 * x);
                    b.mi[l] = 1e-5 * (1.0 + 0.1 * x);
                }
                for q in 0..3 {
                    // Fast approach and separation: both branches of the limit.
                    b.vrel[q][l] = 0.05 * (x - 3.5) * (q as f64 + 1.0);
                    // Lane 1 does not turn.
                    b.wi[q][l] = if l == 1 { 0.0 } else { 2.0 * (x - q as f64) };
                    b.hist[q][l] = if l % 2 == 0 { 1e-4 } else { 1e-9 } * (q as f64 + 1.0);
                }
                b.law[0][l] = 6.0e6;
                b.law[1][l] = 30.0;
                b.law[2][l] = 1.6e7;
                b.law[3][l] = 56.0;
            }
            run(&mut b, &c);
            let mut sticks = 0;
            for l in 0..N {
                let (li, o) = std::hint::black_box(&b).wall_of(l, &c);
                let fnorm = o.elastic + o.damping;
                for q in 0..3 {
                    let f = fnorm * b.d[q][l] + o.tangential[q];
                    assert_eq!(b.force[q][l].to_bits(), f.to_bits(), "lane {l}");
                    let t = if mu_r > 0.0 {
                        -li * o.cross[q] + o.rolling[q]
                    } else {
                        -li * o.cross[q]
                    };
                    assert_eq!(b.torque_i[q][l].to_bits(), t.to_bits());
                    assert_eq!(b.history[q][l].to_bits(), o.history[q].to_bits());
                }
                assert_eq!(b.normal_load[l].to_bits(), fnorm.to_bits());
                assert_eq!(b.energy[l].to_bits(), o.energy.to_bits());
                assert_eq!(b.sticks[l], o.sticks);
                let g3 = |v: &[[f64; N]; 3]| [v[0][l], v[1][l], v[2][l]];
                let w = g3(&b.wi);
                let mut one = Ledger::<N>::default();
                let t = Trial {
                    n: g3(&b.d),
                    li,
                    ..Default::default()
                };
                one.put(l, &t, &o, g3(&b.vrel), [li * w[0], li * w[1], li * w[2]]);
                if mu_r > 0.0 {
                    one.put_rolling(l, o.rolling, w);
                }
                assert_same_ledger(&b.ledger, &one, l);
                check_rolling(&o, w, mu_r, l);
                sticks += o.sticks as usize;
            }
            assert!(sticks > 0 && sticks < N, "{sticks} of {N} stick: both branches tested");
        }
    }

    /// Lane `l` of the ledger's rows, bit for bit.
    fn assert_same_ledger<const N: usize>(a: &Ledger<N>, b: &Ledger<N>, l: usize) {
        for q in 0..3 {
            assert_eq!(a.damping[q][l].to_bits(), b.damping[q][l].to_bits(), "ledger, lane {l}");
            assert_eq!(a.spring[q][l].to_bits(), b.spring[q][l].to_bits(), "ledger, lane {l}");
            assert_eq!(a.normal[q][l].to_bits(), b.normal[q][l].to_bits(), "ledger, lane {l}");
        }
        assert_eq!(a.lever_i[l].to_bits(), b.lever_i[l].to_bits(), "ledger, lane {l}");
        assert_eq!(a.lever_j[l].to_bits(), b.lever_j[l].to_bits(), "ledger, lane {l}");
        for q in 0..3 {
            assert_eq!(a.rolling[q][l].to_bits(), b.rolling[q][l].to_bits(), "ledger, lane {l}");
        }
        assert_eq!(
            a.power_rolling[l].to_bits(),
            b.power_rolling[l].to_bits(),
            "ledger, lane {l}"
        );
        assert_eq!(
            a.power_damping[l].to_bits(),
            b.power_damping[l].to_bits(),
            "ledger, lane {l}"
        );
        assert_eq!(
            a.power_spring[l].to_bits(),
            b.power_spring[l].to_bits(),
            "ledger, lane {l}"
        );
        assert!(a.power_damping[l] != 0.0, "lane {l}: damping does work");
    }

    fn check_width<const N: usize>(run: fn(&mut Lanes<N>, &Consts), some_slide: bool, mu_r: f64) {
        let mut b = Lanes::<N>::default();
        let c = Consts {
            advance: 1e-5,
            friction: true,
            limit: false,
            mu: 0.5,
            ledger: true,
            mu_r,
        };
        for l in 0..N {
            // Over the range of eight lanes for any N: every lane touches.
            let x = l as f64 * (8.0 / N as f64);
            b.d[0][l] = 1.9e-3 + 1e-6 * x;
            b.d[1][l] = 1e-4 * (x - 3.0);
            b.d[2][l] = -2e-4;
            b.ri[l] = 1e-3;
            b.rj[l] = 1e-3 * (1.0 + 0.01 * x);
            b.mi[l] = 1e-5;
            b.mj[l] = 1.1e-5;
            for q in 0..3 {
                b.vrel[q][l] = 0.01 * (x - q as f64);
                // Lane 1's bodies turn together (no roll).
                b.wi[q][l] = if l == 1 { 0.5 * x } else { 3.0 * (q as f64 - x) };
                b.wj[q][l] = 0.5 * x;
                // Large springs slide, small ones stick: both branches.
                let large = some_slide && l % 2 == 0;
                b.hist[q][l] = if large { 1e-4 } else { 1e-9 } * (q as f64 + 1.0);
            }
            b.law[0][l] = 6.0e6;
            b.law[1][l] = 30.0;
            b.law[2][l] = 1.6e7;
            b.law[3][l] = 56.0;
        }
        run(&mut b, &c);
        let mut sticks = 0;
        for l in 0..N {
            // The scalar call, one lane at a time (not through a SIMD loop).
            let (n, _, li, lj, o) = std::hint::black_box(&b).pair_of(l, &c);
            for q in 0..3 {
                let f = (o.elastic + o.damping) * n[q] + o.tangential[q];
                assert_eq!(b.force[q][l].to_bits(), f.to_bits(), "lane {l}");
                let (ti, tj) = if mu_r > 0.0 {
                    (-li * o.cross[q] + o.rolling[q], -lj * o.cross[q] - o.rolling[q])
                } else {
                    (-li * o.cross[q], -lj * o.cross[q])
                };
                assert_eq!(b.torque_i[q][l].to_bits(), ti.to_bits());
                assert_eq!(b.torque_j[q][l].to_bits(), tj.to_bits());
                assert_eq!(b.history[q][l].to_bits(), o.history[q].to_bits());
            }
            assert_eq!(b.sticks[l], o.sticks);
            let g3 = |v: &[[f64; N]; 3]| [v[0][l], v[1][l], v[2][l]];
            let (wi, wj) = (g3(&b.wi), g3(&b.wj));
            let spin = std::array::from_fn(|q| li * wi[q] + lj * wj[q]);
            let mut one = Ledger::<N>::default();
            let t = Trial {
                n,
                li,
                lj,
                ..Default::default()
            };
            one.put(l, &t, &o, g3(&b.vrel), spin);
            if mu_r > 0.0 {
                one.put_rolling(l, o.rolling, minus(wi, wj));
            }
            assert_same_ledger(&b.ledger, &one, l);
            check_rolling(&o, minus(wi, wj), mu_r, l);
            sticks += o.sticks as usize;
        }
        if some_slide {
            assert!(sticks > 0 && sticks < N, "{sticks} of {N} stick: both branches tested");
        } else {
            assert_eq!(sticks, N, "all lanes stick");
        }
    }
}
