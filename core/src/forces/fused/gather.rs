//! The fused stage's pair pass with AVX-512 gathers (x86-64 CPUs with
//! AVX-512 F, VL, BW and DQ; others take the portable batch of
//! [`super::Batch`]). Same operations, same order, same bits: only how the
//! numbers reach the lanes changes.
//!
//! The portable pass spends most of its time moving data, not computing
//! the law: each candidate is tested one at a time, and each touching
//! pair's 24 inputs are loaded one by one from six arrays and stored one
//! by one into the lanes. Here
//!
//! - [`compact`]: eight candidates at a time — their i and j from one load
//!   of the pairs, both positions and radii gathered, the distance test on
//!   all eight, and what the touching ones need later (pair index, i, j,
//!   d = x_i − x_j, R_i, R_j) compressed into [`Found`] in pair order (the
//!   scalar test's operations: |d|² = (d_x² + d_y²) + d_z² against
//!   (R_i + R_j)²);
//! - [`compute`]: eight touching pairs at a time — what `compact` found
//!   loaded as it lies, the rest gathered straight into a lane register,
//!   the law of `forces/fused/lanes.rs` run on them, and each pair's results
//!   handed on in pair order, as the portable batch does (force sums,
//!   state, history, tally);
//! - [`pass`]: the two over a part's candidates, [`CHUNK`] at a time, so
//!   that what `compact` writes is still in the first-level cache when
//!   `compute` reads it; over all of them, or, while it holds, only the
//!   near list the last pass over all of them made (candidates whose gap
//!   was below a margin: in a settled bed nearly every one of them touches).

use std::arch::x86_64::*;

use super::context::{lane_state, Cx, Sums, Tally};
use super::lanes::{self, Aligned, Lanes, L};
use crate::contact::ContactState;
use crate::particles::Vec3;

/// Whether this CPU has what the pass uses (decided once).
pub(super) fn available() -> bool {
    use std::sync::OnceLock;
    static A: OnceLock<bool> = OnceLock::new();
    *A.get_or_init(|| {
        is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx512vl")
            && is_x86_feature_detected!("avx512bw")
            && is_x86_feature_detected!("avx512dq")
    })
}

/// Whether 32-bit gather indices reach every element: 3 i for positions,
/// 3 k for histories, 2 k + 1 for the pairs.
pub(super) fn indices_fit(n: usize, npairs: usize) -> bool {
    let max = i32::MAX as usize;
    n <= max / 3 && npairs <= max / 3
}

/// Mask of the first `m` ≤ 8 lanes.
#[inline(always)]
pub(super) fn first(m: usize) -> __mmask8 {
    (((1u32 << m) - 1) & 0xff) as __mmask8
}

/// The 3-vectors of `base` (a `[Vec3]` as f64) at indices 3·`i3`/3, masked.
macro_rules! gather3 {
    ($valid:expr, $i3:expr, $base:expr) => {
        [
            _mm512_mask_i32gather_pd::<8>(_mm512_setzero_pd(), $valid, $i3, $base),
            _mm512_mask_i32gather_pd::<8>(_mm512_setzero_pd(), $valid, $i3, $base.add(1)),
            _mm512_mask_i32gather_pd::<8>(_mm512_setzero_pd(), $valid, $i3, $base.add(2)),
        ]
    };
}
pub(super) use gather3;

/// Candidates tested by one call of [`compact`].
pub(super) const CHUNK: usize = 256;

/// What [`compact`] found of each touching pair, in pair order, structure of
/// arrays: the pair's index, i, j, d = x_i − x_j and both radii (the
/// values the distance test computed, so `compute` need not gather them
/// again). Room for [`CHUNK`] candidates, the fewer than [`L`] left over
/// from the last chunk, and one vector's store past them.
#[derive(Debug, Clone)]
pub(super) struct Found {
    k: Vec<u32>,
    i: Vec<u32>,
    j: Vec<u32>,
    d: [Vec<f64>; 3],
    ri: Vec<f64>,
    rj: Vec<f64>,
    /// The part's near candidates (see [`pass`]): the pair (i, j) and its
    /// index, `near_len` of them, in pair order, with room for one
    /// vector's store past them.
    near_pairs: Vec<[u32; 2]>,
    near_k: Vec<u32>,
    /// 1 where the near candidate touched at the last evaluation (so that
    /// its contact state, not stored in pair order, need not be read).
    near_was: Vec<u8>,
    near_len: usize,
}

impl Default for Found {
    fn default() -> Self {
        let room = CHUNK + 2 * L;
        let f = || vec![0.0; room];
        Found {
            k: vec![0; room],
            i: vec![0; room],
            j: vec![0; room],
            d: [f(), f(), f()],
            ri: f(),
            rj: f(),
            near_pairs: Vec::new(),
            near_k: Vec::new(),
            near_was: Vec::new(),
            near_len: 0,
        }
    }
}

/// Raw pointers to the fields of a [`Found`] (for the walls' pass, which
/// fills them with its own meaning: see `gather_walls::compact`).
pub(super) struct FoundPtrs {
    pub(super) k: *mut u32,
    pub(super) i: *mut u32,
    pub(super) d: [*mut f64; 3],
    pub(super) ri: *mut f64,
    pub(super) rj: *mut f64,
}

impl Found {
    /// Entries each field has room for.
    pub(super) fn room(&self) -> usize {
        self.k.len()
    }

    /// The fields' pointers, but j's.
    pub(super) fn ptrs(&mut self) -> FoundPtrs {
        let [d0, d1, d2] = &mut self.d;
        FoundPtrs {
            k: self.k.as_mut_ptr(),
            i: self.i.as_mut_ptr(),
            d: [d0.as_mut_ptr(), d1.as_mut_ptr(), d2.as_mut_ptr()],
            ri: self.ri.as_mut_ptr(),
            rj: self.rj.as_mut_ptr(),
        }
    }

    /// `f` applied to each field (the u32 ones, then the f64 ones).
    fn each(&mut self, f32: impl Fn(&mut [u32]), f64: impl Fn(&mut [f64])) {
        for a in [&mut self.k, &mut self.i, &mut self.j] {
            f32(a);
        }
        let [d0, d1, d2] = &mut self.d;
        for a in [d0, d1, d2, &mut self.ri, &mut self.rj] {
            f64(a);
        }
    }

    /// Entries `from..from + m` moved to the front (the pairs a chunk left
    /// for the next one's first batch).
    pub(super) fn shift(&mut self, from: usize, m: usize) {
        self.each(
            |a| a.copy_within(from..from + m, 0),
            |a| a.copy_within(from..from + m, 0),
        );
    }

    /// Entries `m..m + L` copy entry `c` (a touching pair whose results,
    /// in the lanes past the last pair, are ignored).
    pub(super) fn pad(&mut self, c: usize, m: usize) {
        fn rep<T: Copy>(a: &mut [T], c: usize, m: usize) {
            let x = a[c];
            a[m..m + L].fill(x);
        }
        self.each(|a| rep(a, c, m), |a| rep(a, c, m));
    }
}

/// The touching pairs of `pairs` computed and handed on in pair order
/// (see [`compute`]), the candidates tested [`CHUNK`] at a time by
/// [`compact`] and each chunk's whole batches computed before the next is
/// tested (the last chunk's remainder with it).
///
/// The candidates tested are all of `pairs`, or, with `cx.near.use_list`,
/// only the part's near candidates listed by the last pass over all of
/// them: those whose gap was below the margin `cx.near.margin` then. A
/// pass over all of them lists them afresh. A pair not listed cannot touch
/// while no particle has moved half the margin since (checked by the
/// caller), and its contact state is open (that pass reset it), so both
/// passes find the same touching pairs in the same order: the same bits.
/// Whether a listed one touched at the last evaluation is kept in the list
/// (its state is then not open), so the lists hold only while every
/// evaluation takes this pass (the caller sees to that).
///
/// # Safety
/// As [`compact`].
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
pub(super) unsafe fn pass(
    cx: &Cx,
    pairs: &[[u32; 2]],
    ps: &mut [ContactState],
    ph: &mut [Vec3],
    found: &mut Found,
    tally: &mut Tally,
    sums: &mut Sums,
) {
    let from_near = cx.near.use_list;
    let np = if from_near {
        found.near_len
    } else {
        // Room for every candidate and one vector's store past them.
        if found.near_k.len() < pairs.len() + L {
            found.near_k.resize(pairs.len() + L, 0);
            found.near_pairs.resize(pairs.len() + L, [0; 2]);
            found.near_was.resize(pairs.len() + L, 0);
        }
        found.near_len = 0;
        pairs.len()
    };
    let mut have = 0;
    let mut k = 0;
    while k < np {
        let end = (k + CHUNK).min(np);
        have = if from_near {
            compact::<true>(cx, pairs, k, end, ps, ph, found, have)
        } else {
            compact::<false>(cx, pairs, k, end, ps, ph, found, have)
        };
        let whole = if end == np { have } else { have / L * L };
        compute(cx, found, whole, ps, ph, tally, sums);
        found.shift(whole, have - whole);
        have -= whole;
        k = end;
    }
}

/// Tests the candidates `k0..k1` — of `pairs`, or with `FROM_NEAR` of the
/// near list (see [`pass`]) — and appends the touching ones to `found`
/// after its first `have` entries, in pair order; pairs that opened since
/// the last evaluation are reset to open with zero history. Without
/// `FROM_NEAR`, the near candidates are listed too. Returns the new count.
///
/// # Safety
/// [`available`] and [`indices_fit`] hold, every index of `pairs` is below
/// the length of the particle fields, `ps` and `ph` have an entry a pair;
/// with `FROM_NEAR`, the near list is the one the last pass without it
/// made for these `pairs`.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
unsafe fn compact<const FROM_NEAR: bool>(
    cx: &Cx,
    pairs: &[[u32; 2]],
    k0: usize,
    k1: usize,
    ps: &mut [ContactState],
    ph: &mut [Vec3],
    found: &mut Found,
    have: usize,
) -> usize {
    let np = pairs.len();
    // Checked always: the stores below are unchecked.
    assert!(ps.len() == np && ph.len() == np);
    if FROM_NEAR {
        assert!(k0 <= k1 && k1 <= found.near_len && found.near_len <= np);
    } else {
        assert!(k0 <= k1 && k1 <= np);
        assert!(found.near_k.len() >= np + L && found.near_pairs.len() >= np + L && found.near_was.len() >= np + L);
    }
    assert!(found.k.len() >= have + (k1 - k0) + L && found.k.len() < i32::MAX as usize);
    let pos = cx.p.position.as_ptr() as *const f64;
    let rad = cx.p.radius.as_ptr();
    let pp = if FROM_NEAR {
        found.near_pairs.as_ptr() as *const i64
    } else {
        pairs.as_ptr() as *const i64
    };
    // Raw pointers for reads and writes alike (no reference outlives a write).
    let (psm, phm) = (ps.as_mut_ptr(), ph.as_mut_ptr());
    let st = psm as *const i8;
    let (fk, fi, fj) = (found.k.as_mut_ptr(), found.i.as_mut_ptr(), found.j.as_mut_ptr());
    let fd = [
        found.d[0].as_mut_ptr(),
        found.d[1].as_mut_ptr(),
        found.d[2].as_mut_ptr(),
    ];
    let (fri, frj) = (found.ri.as_mut_ptr(), found.rj.as_mut_ptr());
    let (nk, np_out) = (found.near_k.as_mut_ptr(), found.near_pairs.as_mut_ptr() as *mut i64);
    let nwas = found.near_was.as_mut_ptr() as *mut i8;
    let mut near_len = found.near_len;
    let margin = _mm512_set1_pd(cx.near.margin);
    let three = _mm256_set1_epi32(3);
    let step = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let mut m = have;
    let mut k = k0;
    while k < k1 {
        let valid = first((k1 - k).min(L));
        // Pair (i, j) is one 64-bit lane: i low, j high.
        let v = _mm512_maskz_loadu_epi64(valid, pp.add(k));
        let iv = _mm512_cvtepi64_epi32(v);
        let jv = _mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(v));
        let xi = gather3!(valid, _mm256_mullo_epi32(iv, three), pos);
        let xj = gather3!(valid, _mm256_mullo_epi32(jv, three), pos);
        let d = [
            _mm512_sub_pd(xi[0], xj[0]),
            _mm512_sub_pd(xi[1], xj[1]),
            _mm512_sub_pd(xi[2], xj[2]),
        ];
        let d2 = _mm512_add_pd(
            _mm512_add_pd(_mm512_mul_pd(d[0], d[0]), _mm512_mul_pd(d[1], d[1])),
            _mm512_mul_pd(d[2], d[2]),
        );
        let ri = _mm512_mask_i32gather_pd::<8>(_mm512_setzero_pd(), valid, iv, rad);
        let rj = _mm512_mask_i32gather_pd::<8>(_mm512_setzero_pd(), valid, jv, rad);
        let reach = _mm512_add_pd(ri, rj);
        let touching = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(valid, d2, _mm512_mul_pd(reach, reach));
        let ks = if FROM_NEAR {
            _mm256_maskz_loadu_epi32(valid, found.near_k.as_ptr().add(k) as *const i32)
        } else {
            _mm256_add_epi32(_mm256_set1_epi32(k as i32), step)
        };
        if !FROM_NEAR {
            // Near: gap below the margin, (R_i + R_j + margin)² ≥ the
            // reach², so every touching pair is near.
            let wide = _mm512_add_pd(reach, margin);
            let near = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(valid, d2, _mm512_mul_pd(wide, wide));
            _mm512_storeu_epi64(np_out.add(near_len), _mm512_maskz_compress_epi64(near, v));
            _mm256_storeu_si256(nk.add(near_len) as *mut __m256i, _mm256_maskz_compress_epi32(near, ks));
            let touched = _mm256_maskz_compress_epi32(near, _mm256_maskz_set1_epi32(touching, 1));
            _mm_storel_epi64(nwas.add(near_len) as *mut __m128i, _mm256_cvtepi32_epi8(touched));
            near_len += near.count_ones() as usize;
        }
        // The touching lanes, packed to the front, stored whole (the lanes
        // past them are overwritten by the next store or ignored).
        macro_rules! put32 {
            ($to:expr, $x:expr) => {
                _mm256_storeu_si256(
                    $to.add(m) as *mut __m256i,
                    _mm256_maskz_compress_epi32(touching, $x),
                )
            };
        }
        macro_rules! put64 {
            ($to:expr, $x:expr) => {
                _mm512_storeu_pd($to.add(m), _mm512_maskz_compress_pd(touching, $x))
            };
        }
        put32!(fk, ks);
        put32!(fi, iv);
        put32!(fj, jv);
        for q in 0..3 {
            put64!(fd[q], d[q]);
        }
        put64!(fri, ri);
        put64!(frj, rj);
        m += touching.count_ones() as usize;
        // An open pair's history is zero (rare: a branch that predicts).
        let was = if FROM_NEAR {
            // The listed pairs' states are not consecutive: whether each
            // touched at the last evaluation is kept beside them instead.
            let w8 = _mm_maskz_loadu_epi8(valid as __mmask16, nwas.add(k));
            _mm_mask_storeu_epi8(
                nwas.add(k),
                valid as __mmask16,
                _mm_maskz_set1_epi8(touching as __mmask16, 1),
            );
            _mm_test_epi8_mask(w8, w8) as __mmask8
        } else {
            let s8 = _mm_maskz_loadu_epi8(valid as __mmask16, st.add(k));
            _mm_test_epi8_mask(s8, s8) as __mmask8
        };
        let mut opened = (!touching & was & valid) as u32;
        if opened != 0 {
            let mut ka = [0u32; L];
            _mm256_storeu_si256(ka.as_mut_ptr() as *mut __m256i, ks);
            while opened != 0 {
                let q = ka[opened.trailing_zeros() as usize] as usize;
                *psm.add(q) = ContactState::Open;
                *phm.add(q) = Vec3::zeros();
                opened &= opened - 1;
            }
        }
        k += L;
    }
    found.near_len = near_len;
    m
}

/// Computes the first `m` touching pairs of `found` eight at a time in
/// lanes of its own, each batch handed on by [`emit`] (the portable batch's
/// operations).
///
/// # Safety
/// As [`compact`]; `found`'s first `m` entries are what [`compact`] wrote
/// for these `ps`, `ph`.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
unsafe fn compute(
    cx: &Cx,
    found: &mut Found,
    m: usize,
    ps: &mut [ContactState],
    ph: &mut [Vec3],
    tally: &mut Tally,
    sums: &mut Sums,
) {
    if m == 0 {
        return;
    }
    // The lanes are this call's own: the compiler may keep what the law
    // reads and writes in registers instead of memory a caller could see.
    let mut lanes = Lanes::default();
    let b = &mut lanes;
    // Lanes past the last pair repeat the last batch's first (results
    // ignored); a whole last batch leaves the entries after it alone.
    if !m.is_multiple_of(L) {
        found.pad(m / L * L, m);
    }
    assert!(found.k.len() >= m + L);
    let p = &cx.p;
    let vel = p.velocity.as_ptr() as *const f64;
    let spin = p.angular_velocity.as_ptr() as *const f64;
    let all: __mmask8 = 0xff;
    let three = _mm256_set1_epi32(3);
    let single = cx.single_law();
    let one_law = single.is_some();
    if let Some(law) = single {
        b.law = law;
    }
    let mut c = 0;
    while c < m {
        let lanes = (m - c).min(L);
        macro_rules! load32 {
            ($a:expr) => {
                _mm256_loadu_si256($a.as_ptr().add(c) as *const __m256i)
            };
        }
        macro_rules! load64 {
            ($a:expr) => {
                _mm512_loadu_pd($a.as_ptr().add(c))
            };
        }
        let (kv, iv, jv) = (load32!(found.k), load32!(found.i), load32!(found.j));
        let (i3, j3) = (_mm256_mullo_epi32(iv, three), _mm256_mullo_epi32(jv, three));
        let vi = gather3!(all, i3, vel);
        let vj = gather3!(all, j3, vel);
        let wi = gather3!(all, i3, spin);
        let wj = gather3!(all, j3, spin);
        // Taken afresh each batch: `emit` below writes through `ph`.
        let hist = ph.as_ptr() as *const f64;
        let h = gather3!(all, _mm256_mullo_epi32(kv, three), hist);
        macro_rules! put {
            ($lane:expr, $x:expr) => {
                _mm512_storeu_pd($lane.as_mut_ptr(), $x)
            };
        }
        for q in 0..3 {
            put!(b.d[q], load64!(found.d[q]));
            put!(b.vrel[q], _mm512_sub_pd(vi[q], vj[q]));
            put!(b.wi[q], wi[q]);
            put!(b.wj[q], wj[q]);
            put!(b.hist[q], h[q]);
        }
        put!(b.ri, load64!(found.ri));
        put!(b.rj, load64!(found.rj));
        put!(b.mi, _mm512_i32gather_pd::<8>(iv, p.mass.as_ptr()));
        put!(b.mj, _mm512_i32gather_pd::<8>(jv, p.mass.as_ptr()));
        let (mut ia, mut ja, mut ka) = ([0u32; L], [0u32; L], [0u32; L]);
        _mm256_storeu_si256(ia.as_mut_ptr() as *mut __m256i, iv);
        _mm256_storeu_si256(ja.as_mut_ptr() as *mut __m256i, jv);
        _mm256_storeu_si256(ka.as_mut_ptr() as *mut __m256i, kv);
        // One material: the lanes' constants, set before the loop, stay.
        if !one_law {
            for l in 0..L {
                let law = cx.law_of(
                    at!(p.material, ia[l] as usize) as usize,
                    at!(p.material, ja[l] as usize) as usize,
                );
                for (q, x) in law.into_iter().enumerate() {
                    b.law[q][l] = x;
                }
            }
        }
        lanes::run_lanes(b, &cx.pairs);
        emit(cx, b, lanes, &ka, &ia, &ja, tally, ps, ph, sums);
        c += L;
    }
}

/// The x, y, z rows `a` of eight lanes as eight (x, y, z, 0) quadruples,
/// lane l at `out[4 l..4 l + 4]`.
#[inline]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
unsafe fn quads(a: &[[f64; L]; 3], out: &mut [f64; 4 * L]) {
    let (x, y, z) = (
        _mm512_loadu_pd(a[0].as_ptr()),
        _mm512_loadu_pd(a[1].as_ptr()),
        _mm512_loadu_pd(a[2].as_ptr()),
    );
    let zero = _mm512_setzero_pd();
    // (x0 y0 | x2 y2 | x4 y4 | x6 y6), (x1 y1 | …), (z0 0 | z2 0 | …), (z1 0 | …)
    let (xy_even, xy_odd) = (_mm512_unpacklo_pd(x, y), _mm512_unpackhi_pd(x, y));
    let (z_even, z_odd) = (_mm512_unpacklo_pd(z, zero), _mm512_unpackhi_pd(z, zero));
    let lo = _mm512_setr_epi64(0, 1, 8, 9, 2, 3, 10, 11);
    let hi = _mm512_setr_epi64(4, 5, 12, 13, 6, 7, 14, 15);
    // Lanes (0, 2), (1, 3), (4, 6), (5, 7).
    let l02 = _mm512_permutex2var_pd(xy_even, lo, z_even);
    let l13 = _mm512_permutex2var_pd(xy_odd, lo, z_odd);
    let l46 = _mm512_permutex2var_pd(xy_even, hi, z_even);
    let l57 = _mm512_permutex2var_pd(xy_odd, hi, z_odd);
    let o = out.as_mut_ptr();
    _mm512_storeu_pd(o, _mm512_shuffle_f64x2::<0b01_00_01_00>(l02, l13));
    _mm512_storeu_pd(o.add(8), _mm512_shuffle_f64x2::<0b11_10_11_10>(l02, l13));
    _mm512_storeu_pd(o.add(16), _mm512_shuffle_f64x2::<0b01_00_01_00>(l46, l57));
    _mm512_storeu_pd(o.add(24), _mm512_shuffle_f64x2::<0b11_10_11_10>(l46, l57));
}

/// [`super::emit`] with AVX-512: the first `m` lanes of a computed batch
/// handed on in order, with the same operations — states counted and
/// tallied, each pair's force and torques added to the sums (one 256-bit
/// addition a vector: x, y and z as `Vec3`'s, the padding's 0 + 0), state
/// and history written at its index `k[l]`. The overlap ratios are divided
/// out, lane by lane, only in a batch with a lane that may exceed the
/// largest so far (`Tally::overlap`; the same first maximum).
///
/// # Safety
/// As [`compute`]; the lanes' i and j are bodies of `sums` (check_pairs and
/// the part's bounds, as for [`Sums::add`]), their k entries of `ps`, `ph`.
#[allow(clippy::too_many_arguments)]
#[inline]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
unsafe fn emit(
    cx: &Cx,
    b: &Lanes,
    m: usize,
    k: &[u32; L],
    i: &[u32; L],
    j: &[u32; L],
    tally: &mut Tally,
    ps: &mut [ContactState],
    ph: &mut [Vec3],
    sums: &mut Sums,
) {
    let friction = cx.pairs.friction;
    tally.count_lanes(friction, &b.sticks[..m]);
    // A batch with no lane above the bound takes no division (the lanes
    // past m repeat a pair of the batch: see `compute`).
    if tally.any_may_exceed(&b.overlap, &b.ri, &b.rj) {
        let lanes = b.overlap.iter().zip(&b.ri).zip(&b.rj).zip(i).take(m);
        for (((&h, &ri), &rj), &il) in lanes {
            tally.overlap(h, ri, rj, il as usize);
        }
    }
    for &e in &b.energy[..m] {
        tally.energy += e;
    }
    // 64-byte aligned: each of `quads`' stores within one cache line.
    let mut q = Aligned([[0.0; 4 * L]; 4]);
    let q = &mut q.0;
    quads(&b.force, &mut q[0]);
    quads(&b.torque_i, &mut q[1]);
    quads(&b.torque_j, &mut q[2]);
    quads(&b.history, &mut q[3]);
    let (f, t, base) = (
        sums.force.as_mut_ptr() as *mut f64,
        sums.torque.as_mut_ptr() as *mut f64,
        sums.base,
    );
    let (psm, phm) = (ps.as_mut_ptr(), ph.as_mut_ptr());
    macro_rules! lane {
        ($a:expr, $l:expr) => {
            _mm256_loadu_pd($a.as_ptr().add(4 * $l))
        };
    }
    for l in 0..m {
        let (kl, il, jl) = (k[l] as usize, 4 * (i[l] as usize - base), 4 * (j[l] as usize - base));
        let force = lane!(q[0], l);
        _mm256_store_pd(f.add(il), _mm256_add_pd(_mm256_load_pd(f.add(il)), force));
        _mm256_store_pd(t.add(il), _mm256_add_pd(_mm256_load_pd(t.add(il)), lane!(q[1], l)));
        _mm256_store_pd(f.add(jl), _mm256_sub_pd(_mm256_load_pd(f.add(jl)), force));
        _mm256_store_pd(t.add(jl), _mm256_add_pd(_mm256_load_pd(t.add(jl)), lane!(q[2], l)));
        *psm.add(kl) = lane_state(friction, b.sticks[l]);
        // History (x, y, z; its quad's fourth number is the padding).
        let h = &q[3][4 * l..4 * l + 3];
        *phm.add(kl) = Vec3::new(h[0], h[1], h[2]);
    }
}
