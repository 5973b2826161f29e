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
//!   all eight, and the touching ones' indices compressed into the list in
//!   pair order (the scalar test's operations: |d|² = (d_x² + d_y²) + d_z²
//!   against (R_i + R_j)²);
//! - [`compute`]: eight touching pairs at a time — every input gathered
//!   straight into a lane register, the law of [`crate::fused_lanes`] run
//!   on them, and each pair's results handed on in pair order, as the
//!   portable batch does (force sums, state, history, tally).

use std::arch::x86_64::*;

use super::{emit, Cx, Slot, Tally};
use crate::contact::ContactState;
use crate::fused_lanes::{self, Lanes, L};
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
/// 6 k for histories, 2 k + 1 for the pairs.
pub(super) fn indices_fit(n: usize, npairs: usize) -> bool {
    let max = i32::MAX as usize;
    n <= max / 3 && npairs < max / 6
}

/// Mask of the first `m` ≤ 8 lanes.
#[inline(always)]
fn first(m: usize) -> __mmask8 {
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

/// Reduces the candidates `pairs` to the touching ones: their indices, in
/// pair order, into the front of `out` (which has room for
/// `pairs.len()` + [`L`]); pairs that opened since the last evaluation are
/// reset to open with zero history. Returns the count.
///
/// # Safety
/// [`available`] and [`indices_fit`] hold, every index of `pairs` is below
/// the length of the particle fields, `ps` and `ph` have an entry a pair.
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
pub(super) unsafe fn compact(
    cx: &Cx,
    pairs: &[[u32; 2]],
    ps: &mut [ContactState],
    ph: &mut [[Vec3; 2]],
    out: &mut [u32],
) -> usize {
    let np = pairs.len();
    // Checked always: the stores below are unchecked.
    assert!(out.len() >= np + L && ps.len() == np && ph.len() == np);
    let pos = cx.p.position.as_ptr() as *const f64;
    let rad = cx.p.radius.as_ptr();
    let pp = pairs.as_ptr() as *const i64;
    // Raw pointers for reads and writes alike (no reference outlives a write).
    let (psm, phm) = (ps.as_mut_ptr(), ph.as_mut_ptr());
    let st = psm as *const i8;
    let three = _mm256_set1_epi32(3);
    let step = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let mut m = 0;
    let mut k = 0;
    while k < np {
        let valid = first((np - k).min(L));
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
        let reach = _mm512_add_pd(
            _mm512_mask_i32gather_pd::<8>(_mm512_setzero_pd(), valid, iv, rad),
            _mm512_mask_i32gather_pd::<8>(_mm512_setzero_pd(), valid, jv, rad),
        );
        let touching = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(valid, d2, _mm512_mul_pd(reach, reach));
        let s8 = _mm_maskz_loadu_epi8(valid as __mmask16, st.add(k));
        let was = _mm_test_epi8_mask(s8, s8) as __mmask8;
        let ks = _mm256_add_epi32(_mm256_set1_epi32(k as i32), step);
        _mm256_storeu_si256(
            out.as_mut_ptr().add(m) as *mut __m256i,
            _mm256_maskz_compress_epi32(touching, ks),
        );
        m += touching.count_ones() as usize;
        // An open pair's history is zero (rare: a branch that predicts).
        let mut opened = (!touching & was & valid) as u32;
        while opened != 0 {
            let q = k + opened.trailing_zeros() as usize;
            *psm.add(q) = ContactState::Open;
            *phm.add(q) = [Vec3::zeros(); 2];
            opened &= opened - 1;
        }
        k += L;
    }
    m
}

/// Computes the touching pairs `touching[..m]` (indices into `pairs`, as
/// [`compact`] lists them; `touching` has room for `m` + [`L`]) eight at a
/// time in `b`, each batch handed on by [`super::emit`] as the portable
/// batch's is.
///
/// # Safety
/// As [`compact`]; the indices of `touching[..m]` are below `pairs.len()`.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
pub(super) unsafe fn compute(
    cx: &Cx,
    pairs: &[[u32; 2]],
    touching: &[u32],
    m: usize,
    ps: &mut [ContactState],
    ph: &mut [[Vec3; 2]],
    tally: &mut Tally,
    b: &mut Lanes,
    sink: &mut impl FnMut(usize, usize, usize, &Slot),
) {
    assert!(touching.len() >= m + L && ps.len() == pairs.len() && ph.len() == pairs.len());
    let p = &cx.p;
    let pos = p.position.as_ptr() as *const f64;
    let vel = p.velocity.as_ptr() as *const f64;
    let spin = p.angular_velocity.as_ptr() as *const f64;
    let pp = pairs.as_ptr() as *const i32;
    let all: __mmask8 = 0xff;
    let three = _mm256_set1_epi32(3);
    let six = _mm256_set1_epi32(6);
    let one_law = cx.nm == 1;
    let law0 = cx.law_of(0, 0);
    let mut c = 0;
    while c < m {
        let lanes = (m - c).min(L);
        let valid = first(lanes);
        // Lanes past the last pair repeat the first (results ignored).
        let kv = _mm256_mask_blend_epi32(
            valid,
            _mm256_set1_epi32(at!(touching, c) as i32),
            _mm256_loadu_si256(touching.as_ptr().add(c) as *const __m256i),
        );
        let k2 = _mm256_slli_epi32::<1>(kv);
        let iv = _mm256_i32gather_epi32::<4>(pp, k2);
        let jv = _mm256_i32gather_epi32::<4>(pp.add(1), k2);
        let (i3, j3) = (_mm256_mullo_epi32(iv, three), _mm256_mullo_epi32(jv, three));
        let xi = gather3!(all, i3, pos);
        let xj = gather3!(all, j3, pos);
        let vi = gather3!(all, i3, vel);
        let vj = gather3!(all, j3, vel);
        let wi = gather3!(all, i3, spin);
        let wj = gather3!(all, j3, spin);
        // Taken afresh each batch: `emit` below writes through `ph`.
        let hist = ph.as_ptr() as *const f64;
        let h = gather3!(all, _mm256_mullo_epi32(kv, six), hist);
        macro_rules! put {
            ($lane:expr, $x:expr) => {
                _mm512_storeu_pd($lane.as_mut_ptr(), $x)
            };
        }
        for q in 0..3 {
            put!(b.d[q], _mm512_sub_pd(xi[q], xj[q]));
            put!(b.vrel[q], _mm512_sub_pd(vi[q], vj[q]));
            put!(b.wi[q], wi[q]);
            put!(b.wj[q], wj[q]);
            put!(b.hist[q], h[q]);
        }
        put!(b.ri, _mm512_i32gather_pd::<8>(iv, p.radius.as_ptr()));
        put!(b.rj, _mm512_i32gather_pd::<8>(jv, p.radius.as_ptr()));
        put!(b.mi, _mm512_i32gather_pd::<8>(iv, p.mass.as_ptr()));
        put!(b.mj, _mm512_i32gather_pd::<8>(jv, p.mass.as_ptr()));
        let (mut ia, mut ja, mut ka) = ([0u32; L], [0u32; L], [0u32; L]);
        _mm256_storeu_si256(ia.as_mut_ptr() as *mut __m256i, iv);
        _mm256_storeu_si256(ja.as_mut_ptr() as *mut __m256i, jv);
        _mm256_storeu_si256(ka.as_mut_ptr() as *mut __m256i, kv);
        for l in 0..L {
            let law = if one_law {
                law0
            } else {
                cx.law_of(
                    at!(p.material, ia[l] as usize) as usize,
                    at!(p.material, ja[l] as usize) as usize,
                )
            };
            for (q, x) in law.into_iter().enumerate() {
                b.law[q][l] = x;
            }
        }
        fused_lanes::run_lanes(b, &cx.pairs);
        emit(cx, b, lanes, &ka, &ia, &ja, tally, ps, ph, sink);
        c += L;
    }
}
