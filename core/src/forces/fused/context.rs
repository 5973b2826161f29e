//! What the fused stage's passes share: the law's constants of each
//! material pair, the bodies' fields, the per-evaluation context ([`Cx`])
//! with the scalar contact of a pair or a wall, the force and torque sums a
//! part adds to ([`Sums`]), the serial tally of energies, counts and
//! overlaps ([`Tally`]), the slots of touching walls, and a part's arrays
//! ([`PairArrays`], [`WallArrays`], [`Totals`]), which the passes of
//! `fused.rs` read and write.

use crate::contact::hertz_mindlin_liggghts::{HertzHistory, SQRT_FIVE_OVER_SIX};
use crate::contact::ContactState;
use crate::forces::records::{ContactResult, StateCounts};
use crate::forces::work_rates::ContactWorks;
use crate::particles::Vec3;
use crate::walls::WallShape;
use crate::world::World;

use super::lanes::{self, LP};

/// The law's constants for one pair of materials.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct PairLaw {
    /// (4/3) E*: k_n = this · √(R* h), Pa.
    pub(super) kn: f64,
    /// γ_n = this · √(m* √(R* h)).
    pub(super) cn: f64,
    /// 8 G*: k_t = this · √(R* h), Pa.
    pub(super) kt: f64,
    /// γ_t = this · √(m* √(R* h)) (0 without tangential damping).
    pub(super) ct: f64,
}

impl PairLaw {
    pub(super) fn new(law: &HertzHistory, e_star: f64, g_star: f64) -> Self {
        // γ = −2√(5/6) β √(S m*) with S_n = 2E* a, S_t = 8G* a, a = √(R* h).
        let c = -2.0 * SQRT_FIVE_OVER_SIX * law.beta;
        PairLaw {
            kn: 4.0 / 3.0 * e_star,
            cn: c * (2.0 * e_star).sqrt(),
            kt: 8.0 * g_star,
            ct: if law.tangential_damping {
                c * (8.0 * g_star).sqrt()
            } else {
                0.0
            },
        }
    }
}

/// One touching pair's contribution: `force` to i and −`force` to j,
/// `torque_i` to i and `torque_j` to j.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Slot {
    pub(super) force: Vec3,
    pub(super) torque_i: Vec3,
    pub(super) torque_j: Vec3,
}

/// A body's force or torque sum, padded to four numbers (the fourth stays
/// zero), so that the batch on an AVX CPU ([`Sums::add_lanes_avx`]) adds
/// a contribution with one 256-bit load, add and store; the additions of x, y and z are those of `Vec3`.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(32))]
pub(crate) struct Sum4(pub(crate) [f64; 4]);

impl Sum4 {
    pub(super) fn of(v: Vec3) -> Self {
        Sum4([v.x, v.y, v.z, 0.0])
    }
    #[inline(always)]
    pub(super) fn vec(self) -> Vec3 {
        Vec3::new(self.0[0], self.0[1], self.0[2])
    }
    #[inline(always)]
    pub(super) fn add(&mut self, v: &Vec3) {
        self.0[0] += v.x;
        self.0[1] += v.y;
        self.0[2] += v.z;
    }
    #[inline(always)]
    pub(super) fn sub(&mut self, v: &Vec3) {
        self.0[0] -= v.x;
        self.0[1] -= v.y;
        self.0[2] -= v.z;
    }
}

/// Where a part of the pair pass adds its pairs: the force and torque sums
/// of bodies `base..base + force.len()` (every i and j of the part's pairs).
pub(crate) struct Sums<'a> {
    pub(crate) force: &'a mut [Sum4],
    pub(crate) torque: &'a mut [Sum4],
    pub(crate) base: usize,
    /// With the ledger on, where each pair's dissipative forces go, in pair
    /// order (`forces::ContactWorks`).
    pub(crate) work: Option<&'a mut ContactWorks>,
}

impl Sums<'_> {
    /// Pair (i, j)'s contribution, in the order the reference stage adds it:
    /// the force to i, i's torque, minus the force to j, j's torque.
    #[inline(always)]
    pub(super) fn add(&mut self, i: usize, j: usize, sl: &Slot) {
        let (i, j) = (i - self.base, j - self.base);
        // SAFETY: base ≤ i < j < base + len (check_pairs, and the parts'
        // bounds in `passes`), both sums have len entries.
        unsafe {
            self.force.get_unchecked_mut(i).add(&sl.force);
            self.torque.get_unchecked_mut(i).add(&sl.torque_i);
            self.force.get_unchecked_mut(j).sub(&sl.force);
            self.torque.get_unchecked_mut(j).add(&sl.torque_j);
        }
    }

    /// [`Self::add`] of the first `m` lanes of a computed batch, in order
    /// (the same additions), by AVX: each half of the lanes' force and
    /// torques transposed in registers to one padded 4-vector a lane (the
    /// fourth number zero: 0 + 0 and 0 − 0 leave the sums' zero), then
    /// added to the sums with one 256-bit load, operation and store each.
    /// Without `torques` (no friction: every lane's torques are ±0, and a
    /// sum that starts at +0 stays +0 whether they are added or not) only
    /// the forces are added: the same bits.
    ///
    /// # Safety
    /// The CPU has AVX; the lanes' i and j are pairs of the part (as `add`).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(super) unsafe fn add_lanes_avx(
        &mut self,
        b: &lanes::Lanes<LP>,
        m: usize,
        i: &[u32; LP],
        j: &[u32; LP],
        torques: bool,
    ) {
        use std::arch::x86_64::*;
        // (Macros, not closures: a closure is not compiled with the
        // caller's features, and stays a call.)
        macro_rules! quads {
            ($a:expr, $h:expr) => {{
                let row = |q: usize| $a[q][4 * $h..].as_ptr();
                let (x, y, z) = (
                    _mm256_loadu_pd(row(0)),
                    _mm256_loadu_pd(row(1)),
                    _mm256_loadu_pd(row(2)),
                );
                let o = _mm256_setzero_pd();
                // x0 y0 x2 y2, x1 y1 x3 y3, z0 0 z2 0, z1 0 z3 0.
                let (xy0, xy1) = (_mm256_unpacklo_pd(x, y), _mm256_unpackhi_pd(x, y));
                let (z0, z1) = (_mm256_unpacklo_pd(z, o), _mm256_unpackhi_pd(z, o));
                [
                    _mm256_permute2f128_pd::<0x20>(xy0, z0),
                    _mm256_permute2f128_pd::<0x20>(xy1, z1),
                    _mm256_permute2f128_pd::<0x31>(xy0, z0),
                    _mm256_permute2f128_pd::<0x31>(xy1, z1),
                ]
            }};
        }
        let (force, torque) = (
            self.force.as_mut_ptr() as *mut f64,
            self.torque.as_mut_ptr() as *mut f64,
        );
        macro_rules! apply {
            ($op:ident, $s:expr, $v:expr) => {{
                let s = $s;
                _mm256_store_pd(s, $op(_mm256_load_pd(s), $v));
            }};
        }
        if !torques {
            for h in 0..m.div_ceil(4) {
                let f = quads!(b.force, h);
                for (q, f) in f.iter().enumerate().take(m - 4 * h) {
                    let l = 4 * h + q;
                    let (il, jl) = (4 * (i[l] as usize - self.base), 4 * (j[l] as usize - self.base));
                    apply!(_mm256_add_pd, force.add(il), *f);
                    apply!(_mm256_sub_pd, force.add(jl), *f);
                }
            }
            return;
        }
        for h in 0..LP / 4 {
            if 4 * h >= m {
                break;
            }
            let (f, ti, tj) = (quads!(b.force, h), quads!(b.torque_i, h), quads!(b.torque_j, h));
            for q in 0..4 {
                let l = 4 * h + q;
                if l >= m {
                    break;
                }
                let (il, jl) = (4 * (i[l] as usize - self.base), 4 * (j[l] as usize - self.base));
                apply!(_mm256_add_pd, force.add(il), f[q]);
                apply!(_mm256_add_pd, torque.add(il), ti[q]);
                apply!(_mm256_sub_pd, force.add(jl), f[q]);
                apply!(_mm256_add_pd, torque.add(jl), tj[q]);
            }
        }
    }
}

/// One touching particle–wall contact, for the serial reduction.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct WallSlot {
    /// Total force on the particle, N.
    pub(super) force: Vec3,
    /// Normal force (elastic + damping), N.
    pub(super) normal_load: f64,
    pub(super) energy: f64,
    /// Overlap / radius.
    pub(super) overlap_ratio: f64,
}

/// One touching particle–wall contact of the portable walls' pass
/// ([`walls_lanes`]), for the serial reduction: the pass meets them wall
/// by wall, each wall's in particle order, and writes them here one after
/// the other instead of into the (particle, wall) slots, whose entries
/// are far apart (about one particle in eight touches a wall);
/// [`wall_sums_listed`] puts them back in (particle, wall) order.
#[derive(Debug, Clone, Copy)]
pub(super) struct WallTouch {
    /// The particle.
    pub(super) i: u32,
    pub(super) wall: u32,
    pub(super) sticks: bool,
    pub(super) slot: WallSlot,
}

/// A part's [`WallTouch`]es, and where each run of one wall's contacts
/// (one call of [`walls_lanes`], one wall) starts and ends in `list`.
#[derive(Debug, Clone, Default)]
pub(super) struct WallTouched {
    pub(super) list: Vec<WallTouch>,
    pub(super) runs: Vec<(usize, usize)>,
    /// With the ledger on, each contact's dissipative forces, in the order
    /// of `list` (`forces::ContactWorks`).
    pub(super) work: ContactWorks,
}

/// `v` cut at `k`, or two empty slices where `v` is empty (an array kept
/// only with the records).
fn split<T>(v: &mut [T], k: usize) -> (&mut [T], &mut [T]) {
    if v.is_empty() {
        (&mut [], &mut [])
    } else {
        v.split_at_mut(k)
    }
}

/// A part's pair arrays, indexed from its rows' first pair: states,
/// histories and, with the records, records (else empty).
pub(super) struct PairArrays<'a> {
    pub(super) state: &'a mut [ContactState],
    pub(super) history: &'a mut [Vec3],
    pub(super) record: &'a mut [ContactResult],
}

impl<'a> PairArrays<'a> {
    /// The first `k` pairs' and the rest's.
    pub(super) fn split_at(self, k: usize) -> (Self, Self) {
        let (s0, s1) = self.state.split_at_mut(k);
        let (h0, h1) = self.history.split_at_mut(k);
        let (r0, r1) = split(self.record, k);
        let part = |state, history, record| PairArrays { state, history, record };
        (part(s0, h0, r0), part(s1, h1, r1))
    }
}

/// A part's (particle, wall) arrays from its first particle on, a row of
/// one entry a wall for each particle: states, histories and, with the
/// records, slots and records (else empty).
pub(super) struct WallArrays<'a> {
    pub(super) state: &'a mut [ContactState],
    pub(super) history: &'a mut [[Vec3; 2]],
    pub(super) slot: &'a mut [WallSlot],
    pub(super) record: &'a mut [ContactResult],
}

impl WallArrays<'_> {
    /// The first `k` entries and the rest.
    pub(super) fn split_at(&mut self, k: usize) -> (WallArrays<'_>, WallArrays<'_>) {
        let (s0, s1) = self.state.split_at_mut(k);
        let (h0, h1) = self.history.split_at_mut(k);
        let (l0, l1) = split(self.slot, k);
        let (r0, r1) = split(self.record, k);
        let part = |state, history, slot, record| WallArrays {
            state,
            history,
            slot,
            record,
        };
        (part(s0, h0, l0, r0), part(s1, h1, l1, r1))
    }

    /// Entries `c..c + nw` (a particle's row), with the records.
    pub(super) fn row(&mut self, c: usize, nw: usize) -> WallArrays<'_> {
        WallArrays {
            state: &mut self.state[c..c + nw],
            history: &mut self.history[c..c + nw],
            slot: &mut self.slot[c..c + nw],
            record: &mut self.record[c..c + nw],
        }
    }
}

/// A part's bodies' total forces and torques, from its first body on.
pub(super) struct Totals<'a> {
    pub(super) force: &'a mut [Vec3],
    pub(super) torque: &'a mut [Vec3],
}

impl Totals<'_> {
    /// The first `k` bodies' and the rest's.
    pub(super) fn split_at(&mut self, k: usize) -> (Totals<'_>, Totals<'_>) {
        let (f0, f1) = self.force.split_at_mut(k);
        let (t0, t1) = self.torque.split_at_mut(k);
        (Totals { force: f0, torque: t0 }, Totals { force: f1, torque: t1 })
    }
}

/// The particle fields the contacts read, as plain slices (their base
/// pointers stay in registers across the loop).
pub(super) struct Bodies<'a> {
    pub(super) position: &'a [Vec3],
    pub(super) velocity: &'a [Vec3],
    pub(super) angular_velocity: &'a [Vec3],
    pub(super) radius: &'a [f64],
    pub(super) mass: &'a [f64],
    pub(super) material: &'a [u16],
}

/// Per-evaluation constants.
pub(super) struct Cx<'a> {
    pub(super) world: &'a World,
    pub(super) p: Bodies<'a>,
    pub(super) laws: &'a [PairLaw],
    pub(super) nm: usize,
    /// Constants of the particle–particle and particle–wall contacts.
    pub(super) pairs: lanes::Consts,
    pub(super) walls: lanes::Consts,
    /// The pair passes' near lists.
    pub(super) near: NearLists,
    /// Per wall: the particles that can touch it (`forces::near_walls`).
    pub(super) wall_near: &'a [Vec<u32>],
    /// The particles that can touch some wall, in order.
    pub(super) wall_near_any: &'a [u32],
    /// Every particle's radius and mass, where all have the same
    /// ([`one_size`]): the batches hold them once instead of gathering
    /// them for each lane.
    pub(super) one_size: Option<(f64, f64)>,
}

/// Which candidates the pair pass tests (see `fused::rows_pass`).
#[derive(Debug, Clone, Copy)]
pub(super) struct NearLists {
    /// Only the near ones listed by the last pass over all of them (still
    /// valid: same neighbour build and margin, and no particle has moved
    /// half the margin since).
    pub(super) use_list: bool,
    /// Gap below which a candidate is listed as near, m.
    pub(super) margin: f64,
}

/// The portable pair pass's near candidates of one part (see
/// [`rows_pass`]): `len` of them in pair order, each its pair (i, j), its
/// index in the part's pairs, and 1 where it touched at the last
/// evaluation (its contact state is then not open).
#[derive(Debug, Clone, Default)]
pub(super) struct NearList {
    pub(super) pairs: Vec<[u32; 2]>,
    pub(super) k: Vec<u32>,
    pub(super) was: Vec<u8>,
    pub(super) len: usize,
}

/// What one touching contact produced (the compiler drops what a caller
/// does not read).
pub(super) struct Touch {
    pub(super) normal: Vec3,
    pub(super) overlap: f64,
    pub(super) elastic: f64,
    pub(super) damping: f64,
    /// Tangential force on i (spring, capped, plus damping), N.
    pub(super) tangential: Vec3,
    pub(super) tangential_damping: Vec3,
    pub(super) history: Vec3,
    pub(super) state: ContactState,
    pub(super) lever_i: f64,
    pub(super) lever_j: f64,
    /// n̂ × F^t.
    pub(super) cross: Vec3,
    pub(super) energy: f64,
    /// cdt rolling torque on i (−on j), N m (zero without rolling resistance).
    pub(super) rolling: Vec3,
}

impl Touch {
    /// Total force on i, N.
    #[inline(always)]
    pub(super) fn force(&self) -> Vec3 {
        (self.elastic + self.damping) * self.normal + self.tangential
    }

    /// Torques on i and j, N m: the tangential force's at the levers, and
    /// with `rolling` the cdt torque (the same operations as a lane's,
    /// `lanes::lane`).
    #[inline(always)]
    pub(super) fn torques(&self, rolling: bool) -> [Vec3; 2] {
        let (ti, tj) = (-self.lever_i * self.cross, -self.lever_j * self.cross);
        if rolling {
            [ti + self.rolling, tj - self.rolling]
        } else {
            [ti, tj]
        }
    }

    pub(super) fn record(&self) -> ContactResult {
        ContactResult {
            normal: self.normal,
            overlap: self.overlap,
            elastic: self.elastic,
            damping: self.damping,
            energy: self.energy,
            tangential: self.tangential,
            lever_i: self.lever_i,
            lever_j: self.lever_j,
            state: self.state,
            tangential_damping: self.tangential_damping,
            history: self.history,
            moment: self.rolling,
            ..Default::default()
        }
    }
}

impl Cx<'_> {
    /// The law's constants of the material pair (k, l), as [`lanes::core`] takes them.
    #[inline(always)]
    pub(super) fn law_of(&self, k: usize, l: usize) -> [f64; 4] {
        let pl = &self.laws[k * self.nm + l];
        [pl.kn, pl.cn, pl.kt, pl.ct]
    }

    /// With one material, the lanes' rows of its law constants (set once,
    /// they stay); with several, `None` (each lane takes its pair's).
    pub(super) fn single_law<const N: usize>(&self) -> Option<[[f64; N]; 4]> {
        (self.nm == 1).then(|| self.law_of(0, 0).map(|x| [x; N]))
    }

    /// A [`Touch`] from [`lanes::core`]'s result.
    #[inline(always)]
    pub(super) fn touch(normal: [f64; 3], h: f64, lever_i: f64, lever_j: f64, o: &lanes::Out) -> Touch {
        let v = |a: [f64; 3]| Vec3::new(a[0], a[1], a[2]);
        Touch {
            normal: v(normal),
            overlap: h,
            elastic: o.elastic,
            damping: o.damping,
            tangential: v(o.tangential),
            tangential_damping: v(o.tangential_damping),
            history: v(o.history),
            state: if o.sticks {
                ContactState::Static
            } else {
                ContactState::Sliding
            },
            lever_i,
            lever_j,
            cross: v(o.cross),
            energy: o.energy,
            rolling: v(o.rolling),
        }
    }

    /// Pair (i, j), touching, one at a time (the same operations as a lane
    /// of [`lanes::Lanes`], hence the same bits): `d` = x_i − x_j.
    #[inline(always)]
    pub(super) fn pair(&self, i: usize, j: usize, d: Vec3, hist: &Vec3) -> Touch {
        let p = &self.p;
        let a = |v: Vec3| [v.x, v.y, v.z];
        let d = a(d);
        let inputs = lanes::PairInputs {
            d,
            ri: at!(p.radius, i),
            rj: at!(p.radius, j),
            mi: at!(p.mass, i),
            mj: at!(p.mass, j),
            vrel: a(at!(p.velocity, i) - at!(p.velocity, j)),
            wi: a(at!(p.angular_velocity, i)),
            wj: a(at!(p.angular_velocity, j)),
            hist: a(*hist),
            law: self.law_of(at!(p.material, i) as usize, at!(p.material, j) as usize),
        };
        let (n, h, li, lj, o) = lanes::pair(&inputs, d[0] * d[0] + d[1] * d[1] + d[2] * d[2], &self.pairs);
        Self::touch(n, h, li, lj, &o)
    }

    /// Particle i against wall `wi`: the normal (from the wall to the
    /// particle) and the overlap, if touching.
    #[inline(always)]
    pub(super) fn wall_geometry(&self, i: usize, wi: usize) -> Option<(Vec3, f64)> {
        let p = &self.p;
        let wall = &self.world.walls[wi];
        let (x, r) = (at!(p.position, i), at!(p.radius, i));
        match wall.shape {
            WallShape::Plane { point, normal } => {
                let h = r - (x - point).dot(&normal);
                (h > 0.0).then_some((normal, h))
            }
            WallShape::Cylinder { axis_x, axis_y, radius } => {
                let (dx, dy) = (x.x - axis_x, x.y - axis_y);
                let rho2 = dx * dx + dy * dy;
                // Inside the inner cylinder of radius R − r: no contact
                // (rho + r − R ≤ 0), without the square root.
                let inner = radius - r;
                if inner > 0.0 && rho2 <= inner * inner {
                    return None;
                }
                let c = wall.touch(&x, r, 0.0)?;
                (c.overlap > 0.0).then_some((c.normal, c.overlap))
            }
        }
    }

    /// The particles of `a0..a0 + len` (`len` = the part's wall states `ws`
    /// over `nw`) touching wall `wi`, without a branch on the test (the
    /// decisions of [`Self::wall_geometry`]), among those that can
    /// (`forces::near_walls`): their offsets from `a0` into the front of `list`,
    /// those whose contact opened since the last evaluation into its back.
    /// Returns both counts.
    #[inline(always)]
    pub(super) fn wall_scan(
        &self,
        wi: usize,
        a0: usize,
        ws: &[ContactState],
        nw: usize,
        list: &mut [u32],
    ) -> (usize, usize) {
        let p = &self.p;
        let len = ws.len() / nw;
        let near = &self.wall_near[wi];
        let near =
            &near[near.partition_point(|&i| (i as usize) < a0)..near.partition_point(|&i| (i as usize) < a0 + len)];
        assert!(list.len() >= near.len() && a0 + len <= p.radius.len());
        let end = list.len() - 1;
        let (mut m, mut opened) = (0, 0);
        macro_rules! scan {
            (|$x:ident, $r:ident| $touches:expr) => {
                for &i in near {
                    let (i, q) = (i as usize, i as usize - a0);
                    let ($x, $r) = (at!(p.position, i), at!(p.radius, i));
                    let t: bool = $touches;
                    let was = ws[q * nw + wi] != ContactState::Open;
                    list[m] = q as u32;
                    list[end - opened] = q as u32;
                    m += t as usize;
                    opened += (!t & was) as usize;
                }
            };
        }
        match self.world.walls[wi].shape {
            WallShape::Plane { point, normal } => scan!(|x, r| r - (x - point).dot(&normal) > 0.0),
            WallShape::Cylinder { axis_x, axis_y, radius } => scan!(|x, r| {
                let (dx, dy) = (x.x - axis_x, x.y - axis_y);
                let rho2 = dx * dx + dy * dy;
                let inner = radius - r;
                let inside = (inner > 0.0) & (rho2 <= inner * inner);
                !inside & ((rho2.sqrt() + r) - radius > 0.0)
            }),
        }
        (m, opened)
    }

    /// Particle i against wall `wi`, if touching.
    #[inline(always)]
    pub(super) fn wall(&self, i: usize, wi: usize, hist: &Vec3) -> Option<Touch> {
        let p = &self.p;
        let wall = &self.world.walls[wi];
        let (normal, h) = self.wall_geometry(i, wi)?;
        let a = |v: Vec3| [v.x, v.y, v.z];
        let n = a(normal);
        let inputs = lanes::PairInputs {
            d: n,
            ri: at!(p.radius, i),
            rj: 0.0,
            mi: at!(p.mass, i),
            mj: 0.0,
            vrel: a(at!(p.velocity, i) - wall.velocity),
            wi: a(at!(p.angular_velocity, i)),
            wj: [0.0; 3],
            hist: a(*hist),
            law: self.law_of(at!(p.material, i) as usize, wall.material as usize),
        };
        let (li, o) = lanes::wall(&inputs, h, &self.walls);
        Some(Self::touch(n, h, li, 0.0, &o))
    }

    /// The touching candidates of row `k0..k1` of particle i into `out`
    /// (no branch on the distance test or the state); pairs that opened are
    /// reset, and with `FULL` the open ones' records written. With `LIST`,
    /// the row's near candidates (gap below `self.near.margin`: |d|² <
    /// (R_i + R_j + margin)², so every touching one is near) are appended
    /// to `near`, with whether each touched. Returns the count.
    #[inline(always)]
    pub(super) fn touching_of_row<const FULL: bool, const LIST: bool>(
        &self,
        i: usize,
        (k0, k1): (usize, usize),
        pairs: &[[u32; 2]],
        arrays: &mut PairArrays,
        out: &mut [u32],
        near: &mut NearList,
    ) -> usize {
        // Plain slices (not through `arrays`): their bases stay in registers.
        let (ps, ph, rec) = (&mut *arrays.state, &mut *arrays.history, &mut *arrays.record);
        let p = &self.p;
        let (xi, ri) = (at!(p.position, i), at!(p.radius, i));
        let margin = self.near.margin;
        let (mut m, mut opened, mut nl) = (0, 0, near.len);
        if LIST {
            assert!(k1 <= pairs.len() && pairs.len() <= near.k.len());
            assert!(near.pairs.len() == near.k.len() && near.was.len() == near.k.len());
        }
        for k in k0..k1 {
            let j = at!(pairs, k)[1] as usize;
            let d = xi - at!(p.position, j);
            let reach = ri + at!(p.radius, j);
            let d2 = d.norm_squared();
            let touching = d2 < reach * reach;
            // The touching candidates from the front of `out`, the pairs
            // that opened since the last evaluation from its back: both
            // written every time, the cursors advanced by the tests.
            let was = at!(ps, k) != ContactState::Open;
            // SAFETY: `out` has room for the longest row (see `evaluate_with`),
            // and m + opened never exceeds the row's length.
            unsafe {
                *out.get_unchecked_mut(m) = k as u32;
                *out.get_unchecked_mut(out.len() - 1 - opened) = k as u32;
            }
            m += touching as usize;
            opened += (!touching & was) as usize;
            if FULL && !touching {
                rec[k] = open();
            }
            if LIST {
                let wide = reach + margin;
                // SAFETY: `near` has room for every candidate of the part
                // (asserted), and nl counts at most the candidates before k.
                unsafe {
                    *near.pairs.get_unchecked_mut(nl) = [i as u32, j as u32];
                    *near.k.get_unchecked_mut(nl) = k as u32;
                    *near.was.get_unchecked_mut(nl) = touching as u8;
                }
                nl += (d2 < wide * wide) as usize;
            }
        }
        if LIST {
            near.len = nl;
        }
        // An open pair's history is zero.
        for q in 0..opened {
            let k = out[out.len() - 1 - q] as usize;
            ps[k] = ContactState::Open;
            ph[k] = Vec3::zeros();
        }
        m
    }
}

/// Running reductions of the pair pass, combined in pair order.
#[derive(Clone, Copy)]
pub(super) struct Tally {
    pub(super) counts: StateCounts,
    pub(super) worst: (f64, usize),
    pub(super) energy: f64,
}

impl Tally {
    pub(super) fn new() -> Self {
        Tally {
            counts: StateCounts::default(),
            worst: (0.0, usize::MAX),
            energy: 0.0,
        }
    }
    /// One contact of particle i, its overlap ratio computed.
    #[inline(always)]
    pub(super) fn add(&mut self, state: ContactState, ratio: f64, i: usize, energy: f64) {
        self.counts.add(state);
        if ratio > self.worst.0 {
            self.worst = (ratio, i);
        }
        self.energy += energy;
    }
    /// The worst overlap with particle i's contact of overlap `h` between
    /// radii `ri`, `rj`: the ratio h / min(R_i, R_j), as the scalar stage
    /// takes it, divided out only where it can exceed the worst so far
    /// ([`may_exceed`]). The same first maximum, without a division a
    /// contact.
    #[inline(always)]
    pub(super) fn overlap(&mut self, h: f64, ri: f64, rj: f64, i: usize) {
        let r = ri.min(rj);
        if h > may_exceed(self.worst.0, r) {
            let ratio = h / r;
            if ratio > self.worst.0 {
                self.worst = (ratio, i);
            }
        }
    }
    /// Whether some lane of a batch may have an overlap ratio above the
    /// worst so far: [`Tally::overlap`]'s bound on all N lanes at once (no branch a lane), with the worst at the batch's
    /// start. The worst only grows along the batch, and the bound with it,
    /// so a lane below this bound is below its own: where none is above,
    /// taking `overlap` lane by lane would change nothing.
    #[inline(always)]
    pub(super) fn any_may_exceed<const N: usize>(&self, h: &[f64; N], ri: &[f64; N], rj: &[f64; N]) -> bool {
        let worst = self.worst.0;
        let mut any = false;
        for l in 0..N {
            any |= h[l] > may_exceed(worst, ri[l].min(rj[l]));
        }
        any
    }
    /// Counts the states of a computed batch's lanes (`sticks`, the first
    /// `m`): static where a lane sticks (with friction), else sliding —
    /// without a branch on each lane (which lanes stick is unpredictable).
    #[inline(always)]
    pub(super) fn count_lanes(&mut self, friction: bool, sticks: &[bool]) {
        let sticking = if friction {
            sticks.iter().map(|&s| s as usize).sum()
        } else {
            0
        };
        self.counts.static_ += sticking;
        self.counts.sliding += sticks.len() - sticking;
    }
    /// `other` follows `self` in pair order.
    pub(super) fn then(mut self, other: Tally) -> Tally {
        let (a, b) = (&mut self.counts, other.counts);
        a.static_ += b.static_;
        a.rolling += b.rolling;
        a.sliding += b.sliding;
        a.wall += b.wall;
        if other.worst.0 > self.worst.0 {
            self.worst = other.worst;
        }
        self.energy += other.energy;
        self
    }
}

/// A computed pair lane's contact state (see [`Tally::count_lanes`]).
#[inline(always)]
pub(super) fn lane_state(friction: bool, sticks: bool) -> ContactState {
    if friction && sticks {
        ContactState::Static
    } else {
        ContactState::Sliding
    }
}

/// An open contact's record (as the reference writes it).
pub(super) fn open() -> ContactResult {
    ContactResult {
        overlap: -1.0,
        ..Default::default()
    }
}

/// A bound below which an overlap h cannot have h / r > `worst`: if the
/// rounded quotient h / r exceeds `worst`, then h ≥ worst · r (1 − 2⁻⁵³),
/// while this product, rounded twice, stays below worst · r (1 − 10⁻¹²)
/// (1 + 2⁻⁵³)², which is smaller (normal numbers). So skipping the
/// division at h ≤ the bound never skips a new maximum.
#[inline(always)]
pub(super) fn may_exceed(worst: f64, r: f64) -> f64 {
    worst * r * MAY_EXCEED
}

/// [`may_exceed`]'s factor 1 − 10⁻¹².
pub(super) const MAY_EXCEED: f64 = 1.0 - 1e-12;
