//! The fused stage's particle–wall pass with AVX-512 gathers (the CPUs of
//! [`super::gather`]; others take the portable [`super::walls_lanes`]).
//! Same operations, same order, same bits as the portable pass: only how
//! the numbers reach the lanes changes.
//!
//! The portable pass tests each listed particle against a wall one at a
//! time, computes a touching one's geometry a second time, and stores its
//! 20 inputs into the lanes one by one. Here, for each wall in turn:
//!
//! - [`compact`]: eight listed particles at a time ([`super::near_walls`]'s
//!   list, in its order) — positions and radii gathered, the wall's test
//!   and geometry on all eight (the scalar [`super::Cx::wall_geometry`]'s
//!   operations), and what the touching ones need later (contact index,
//!   particle, normal, overlap, radius) compressed into [`Found`] in list
//!   order; contacts that opened since the last evaluation are reset;
//! - [`compute`]: eight touching contacts at a time — the rest of their
//!   inputs gathered straight into lane registers, the law of
//!   `forces/fused/lanes.rs` run on them, and each contact handed on in
//!   order, as the portable batch does: added to its particle's totals,
//!   its slot, state and history written;
//!
//! [`CHUNK`] particles at a time, so that what `compact` writes is still in
//! the first-level cache when `compute` reads it.

use std::arch::x86_64::*;

use super::context::{Cx, WallSlot};
use super::gather::{first, gather3, Found, CHUNK};
use super::lanes::{self, WallLanes, L};
use crate::contact::ContactState;
use crate::particles::Vec3;
use crate::walls::WallShape;

/// Whether 32-bit gather indices reach every wall contact's history
/// (6 c for the n·nw contacts) and every position (3 i).
pub(super) fn indices_fit(n: usize, nw: usize) -> bool {
    let max = i32::MAX as usize;
    n <= max / 3 && n.saturating_mul(nw.max(1)) < max / 6
}

/// The walls of a part's bodies `a0..a0 + fo.len()`, one wall after the
/// other, each touching contact added to its particle's totals `fo`, `to`
/// (indexed from `a0`) in the listed order: the additions of
/// [`super::walls_lanes`]. `ws`, `wh`, `wsl` hold the part's contacts,
/// `nw` a body; `found` is the part's scratch.
///
/// # Safety
/// [`super::gather::available`] and [`indices_fit`] hold, `ws`, `wh` and
/// `wsl` have `nw` entries for each of the part's bodies, and every listed
/// particle is below the length of the particle fields.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
pub(super) unsafe fn pass(
    cx: &Cx,
    a0: usize,
    fo: &mut [Vec3],
    to: &mut [Vec3],
    ws: &mut [ContactState],
    wh: &mut [[Vec3; 2]],
    wsl: &mut [WallSlot],
    found: &mut Found,
) {
    let nw = cx.world.walls.len();
    let len = fo.len();
    // Checked always: the accesses below are unchecked.
    assert!(to.len() == len && ws.len() == len * nw && wh.len() == len * nw && wsl.len() == len * nw);
    assert!(a0 + len <= cx.p.radius.len());
    for wi in 0..nw {
        let near = &cx.wall_near[wi];
        let near =
            &near[near.partition_point(|&i| (i as usize) < a0)..near.partition_point(|&i| (i as usize) < a0 + len)];
        let mut have = 0;
        let mut k = 0;
        while k < near.len() {
            let end = (k + CHUNK).min(near.len());
            have = compact(cx, wi, a0, &near[k..end], ws, wh, found, have);
            let whole = if end == near.len() { have } else { have / L * L };
            compute(cx, wi, a0, found, whole, fo, to, ws, wh, wsl);
            found.shift(whole, have - whole);
            have -= whole;
            k = end;
        }
    }
}

/// Tests the listed particles `near` (all of the part) against wall `wi`
/// and appends the touching ones to `found` after its first `have`
/// entries, in list order: `k` the contact's index in the part's arrays,
/// `i` the particle, `d` the normal (from the wall to the particle), `ri`
/// the overlap, `rj` the radius. Contacts that opened since the last
/// evaluation are reset to open with zero history. Returns the new count.
///
/// # Safety
/// As [`pass`], with `near.len()` ≤ [`CHUNK`].
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
unsafe fn compact(
    cx: &Cx,
    wi: usize,
    a0: usize,
    near: &[u32],
    ws: &mut [ContactState],
    wh: &mut [[Vec3; 2]],
    found: &mut Found,
    have: usize,
) -> usize {
    let nw = cx.world.walls.len();
    assert!(near.len() <= CHUNK && found.room() >= have + near.len() + L);
    let pos = cx.p.position.as_ptr() as *const f64;
    let rad = cx.p.radius.as_ptr();
    let np = near.as_ptr() as *const i32;
    let (wsm, whm) = (ws.as_mut_ptr(), wh.as_mut_ptr());
    let three = _mm256_set1_epi32(3);
    let (a0v, nwv, wiv) = (
        _mm256_set1_epi32(a0 as i32),
        _mm256_set1_epi32(nw as i32),
        _mm256_set1_epi32(wi as i32),
    );
    let zero = _mm512_setzero_pd();
    let sign = _mm512_set1_pd(-0.0);
    let shape = &cx.world.walls[wi].shape;
    let mut m = have;
    let mut k = 0;
    while k < near.len() {
        let cnt = (near.len() - k).min(L);
        let valid = first(cnt);
        let iv = _mm256_maskz_loadu_epi32(valid, np.add(k));
        let x = gather3!(valid, _mm256_mullo_epi32(iv, three), pos);
        let r = _mm512_mask_i32gather_pd::<8>(zero, valid, iv, rad);
        // The wall's test and, where it touches, normal and overlap: the
        // operations of `Cx::wall_geometry` (and of `Cx::wall_scan`).
        let (touching, n, h) = match *shape {
            WallShape::Plane { point, normal } => {
                let d = [
                    _mm512_sub_pd(x[0], _mm512_set1_pd(point.x)),
                    _mm512_sub_pd(x[1], _mm512_set1_pd(point.y)),
                    _mm512_sub_pd(x[2], _mm512_set1_pd(point.z)),
                ];
                let dot = _mm512_add_pd(
                    _mm512_add_pd(
                        _mm512_mul_pd(d[0], _mm512_set1_pd(normal.x)),
                        _mm512_mul_pd(d[1], _mm512_set1_pd(normal.y)),
                    ),
                    _mm512_mul_pd(d[2], _mm512_set1_pd(normal.z)),
                );
                let h = _mm512_sub_pd(r, dot);
                let n = [
                    _mm512_set1_pd(normal.x),
                    _mm512_set1_pd(normal.y),
                    _mm512_set1_pd(normal.z),
                ];
                (_mm512_mask_cmp_pd_mask::<_CMP_GT_OQ>(valid, h, zero), n, h)
            }
            WallShape::Cylinder { axis_x, axis_y, radius } => {
                let (dx, dy) = (
                    _mm512_sub_pd(x[0], _mm512_set1_pd(axis_x)),
                    _mm512_sub_pd(x[1], _mm512_set1_pd(axis_y)),
                );
                let rho2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
                let inner = _mm512_sub_pd(_mm512_set1_pd(radius), r);
                let inside = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(inner, zero)
                    & _mm512_cmp_pd_mask::<_CMP_LE_OQ>(rho2, _mm512_mul_pd(inner, inner));
                let rho = _mm512_sqrt_pd(rho2);
                let h = _mm512_sub_pd(_mm512_add_pd(rho, r), _mm512_set1_pd(radius));
                let touching = !inside & _mm512_mask_cmp_pd_mask::<_CMP_GT_OQ>(valid, h, zero);
                // (−dx/ρ, −dy/ρ, 0) where ρ > 0, else x̂ (on the axis).
                let on_axis = !_mm512_cmp_pd_mask::<_CMP_GT_OQ>(rho, zero);
                let n = [
                    _mm512_mask_blend_pd(
                        on_axis,
                        _mm512_div_pd(_mm512_xor_pd(dx, sign), rho),
                        _mm512_set1_pd(1.0),
                    ),
                    _mm512_mask_blend_pd(on_axis, _mm512_div_pd(_mm512_xor_pd(dy, sign), rho), zero),
                    zero,
                ];
                (touching, n, h)
            }
        };
        let qv = _mm256_sub_epi32(iv, a0v);
        let cv = _mm256_add_epi32(_mm256_mullo_epi32(qv, nwv), wiv);
        let mut c = [0u32; L];
        _mm256_storeu_si256(c.as_mut_ptr() as *mut __m256i, cv);
        let mut was = 0u32;
        for (l, &cl) in c.iter().enumerate().take(cnt) {
            was |= ((*wsm.add(cl as usize) != ContactState::Open) as u32) << l;
        }
        let ptr = found.ptrs();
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
        put32!(ptr.k, cv);
        put32!(ptr.i, iv);
        for q in 0..3 {
            put64!(ptr.d[q], n[q]);
        }
        put64!(ptr.ri, h);
        put64!(ptr.rj, r);
        m += touching.count_ones() as usize;
        // A contact that opened: open, with zero history (rare).
        let mut opened = !(touching as u32) & was;
        while opened != 0 {
            let cl = c[opened.trailing_zeros() as usize] as usize;
            *wsm.add(cl) = ContactState::Open;
            *whm.add(cl) = [Vec3::zeros(); 2];
            opened &= opened - 1;
        }
        k += L;
    }
    m
}

/// Computes the first `m` touching contacts of `found` (as [`compact`]
/// wrote them for wall `wi`) eight at a time in lanes of their own, and
/// hands each on in order: its force and torque added to its particle's
/// totals `fo`, `to` (from `a0`), its slot, state and history written at
/// its index (the portable batch's `WallBatch::flush`).
///
/// # Safety
/// As [`pass`]; `found`'s first `m` entries are what [`compact`] wrote.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
unsafe fn compute(
    cx: &Cx,
    wi: usize,
    a0: usize,
    found: &mut Found,
    m: usize,
    fo: &mut [Vec3],
    to: &mut [Vec3],
    ws: &mut [ContactState],
    wh: &mut [[Vec3; 2]],
    wsl: &mut [WallSlot],
) {
    if m == 0 {
        return;
    }
    let mut lanes = WallLanes::default();
    let b = &mut lanes;
    if !m.is_multiple_of(L) {
        found.pad(m / L * L, m);
    }
    assert!(found.room() >= m + L);
    let p = &cx.p;
    let wall = &cx.world.walls[wi];
    let vel = p.velocity.as_ptr() as *const f64;
    let spin = p.angular_velocity.as_ptr() as *const f64;
    let all: __mmask8 = 0xff;
    let three = _mm256_set1_epi32(3);
    let six = _mm256_set1_epi32(6);
    let one_law = cx.nm == 1;
    if one_law {
        for (q, x) in cx.law_of(0, wall.material as usize).into_iter().enumerate() {
            b.law[q] = [x; L];
        }
    }
    let vw = [
        _mm512_set1_pd(wall.velocity.x),
        _mm512_set1_pd(wall.velocity.y),
        _mm512_set1_pd(wall.velocity.z),
    ];
    let (fom, tom, wsm, wslm) = (fo.as_mut_ptr(), to.as_mut_ptr(), ws.as_mut_ptr(), wsl.as_mut_ptr());
    let mut c = 0;
    while c < m {
        let lanes = (m - c).min(L);
        let ptr = found.ptrs();
        let (cv, iv) = (
            _mm256_loadu_si256(ptr.k.add(c) as *const __m256i),
            _mm256_loadu_si256(ptr.i.add(c) as *const __m256i),
        );
        let i3 = _mm256_mullo_epi32(iv, three);
        let v = gather3!(all, i3, vel);
        let w = gather3!(all, i3, spin);
        // Taken afresh each batch: the batch before wrote through `wh`.
        let hist = wh.as_ptr() as *const f64;
        let hv = gather3!(all, _mm256_mullo_epi32(cv, six), hist);
        macro_rules! put {
            ($lane:expr, $x:expr) => {
                _mm512_storeu_pd($lane.as_mut_ptr(), $x)
            };
        }
        for q in 0..3 {
            put!(b.n[q], _mm512_loadu_pd(ptr.d[q].add(c)));
            put!(b.vrel[q], _mm512_sub_pd(v[q], vw[q]));
            put!(b.w[q], w[q]);
            put!(b.hist[q], hv[q]);
        }
        let (h, r) = (_mm512_loadu_pd(ptr.ri.add(c)), _mm512_loadu_pd(ptr.rj.add(c)));
        put!(b.h, h);
        put!(b.r, r);
        put!(b.m, _mm512_i32gather_pd::<8>(iv, p.mass.as_ptr()));
        let (mut ia, mut ca, mut ratio) = ([0u32; L], [0u32; L], [0.0; L]);
        _mm256_storeu_si256(ia.as_mut_ptr() as *mut __m256i, iv);
        _mm256_storeu_si256(ca.as_mut_ptr() as *mut __m256i, cv);
        _mm512_storeu_pd(ratio.as_mut_ptr(), _mm512_div_pd(h, r));
        if !one_law {
            for (l, &il) in ia.iter().enumerate() {
                let law = cx.law_of(at!(p.material, il as usize) as usize, wall.material as usize);
                for (q, x) in law.into_iter().enumerate() {
                    b.law[q][l] = x;
                }
            }
        }
        lanes::run_wall_lanes(b, &cx.walls);
        let g = |a: &[[f64; L]; 3], l: usize| Vec3::new(a[0][l], a[1][l], a[2][l]);
        for l in 0..lanes {
            let (q, cl) = (ia[l] as usize - a0, ca[l] as usize);
            let force = g(&b.force, l);
            *fom.add(q) += force;
            *tom.add(q) += g(&b.torque, l);
            *wslm.add(cl) = WallSlot {
                force,
                normal_load: b.normal_load[l],
                energy: b.energy[l],
                overlap_ratio: ratio[l],
            };
            *wsm.add(cl) = if b.sticks[l] {
                ContactState::Static
            } else {
                ContactState::Sliding
            };
            let hm = wh.as_mut_ptr().add(cl);
            *hm = [g(&b.history, l), Vec3::zeros()];
        }
        c += L;
    }
}
