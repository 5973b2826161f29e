//! How a body sums its contacts, shared by every stage: the normal load
//! and the tangential force and torques a record exerts on each of its
//! bodies, the ledger's share of each, and the loops over
//! contacts or bodies whose results do not depend on the thread count.

use rayon::prelude::*;

use crate::contact::ContactState;
use crate::particles::Vec3;

use super::mechanisms::{bucket, DAMPING, MECHANISMS, TWIST};
use super::records::ContactResult;

/// Runs `f(index, item)` over a slice, in parallel when asked; each call
/// writes only its own item, so the result does not depend on threads.
pub(super) fn each<T: Send, F: Fn(usize, &mut T) + Sync + Send>(v: &mut [T], parallel: bool, f: F) {
    if parallel {
        v.par_iter_mut().enumerate().for_each(|(k, x)| f(k, x));
    } else {
        v.iter_mut().enumerate().for_each(|(k, x)| f(k, x));
    }
}

/// As [`each`], over consecutive chunks of `size` (a particle's wall contacts).
pub(super) fn each_chunk<T: Send, F: Fn(usize, &mut [T]) + Sync + Send>(
    v: &mut [T],
    size: usize,
    parallel: bool,
    f: F,
) {
    if size == 0 {
        return;
    }
    if parallel {
        v.par_chunks_mut(size).enumerate().for_each(|(k, x)| f(k, x));
    } else {
        v.chunks_mut(size).enumerate().for_each(|(k, x)| f(k, x));
    }
}

/// `v` turned into the plane normal to `n`, keeping its length (history
/// stored in the world frame follows the rotating contact; rapier's
/// tangent warm start does the same).
#[inline]
pub(crate) fn onto_plane(v: &Vec3, n: &Vec3) -> Vec3 {
    let t = v - v.dot(n) * n;
    let (a, b) = (v.norm(), t.norm());
    if b > 0.0 {
        t * (a / b)
    } else {
        Vec3::zeros()
    }
}

/// A touching contact's normal force on its body i (`sign` 1) or j (−1), N.
#[inline(always)]
pub(crate) fn normal_load(r: &ContactResult, sign: f64) -> Vec3 {
    sign * (r.elastic + r.damping) * r.normal
}

/// A touching contact's tangential force, lever torque plus moment, and
/// (with `twist`) twisting torque on its body i (`sign` 1, `lever` R'_i) or
/// j (−1, R'_j). Each body adds `force` to its force and `torque + twist`
/// to its torque, contact by contact in pair order, then walls.
#[inline(always)]
pub(crate) fn tangential_contribution(r: &ContactResult, sign: f64, lever: f64, twist: bool) -> (Vec3, Vec3, Vec3) {
    let ft = sign * r.tangential;
    // Lever torque (contact point − centre) × force: −R'_i n̂ × F^t on i and
    // (R'_j n̂) × (−F^t) = −R'_j n̂ × F^t on j, the same sign on both.
    let tq = -lever * r.normal.cross(&r.tangential) + sign * r.moment;
    let tw = if twist { sign * r.twist } else { Vec3::zeros() };
    (ft, tq, tw)
}

/// The ledger's share of one touching contact of the paper's law on one of
/// its bodies (`sign`, and `contribution` = [`tangential_contribution`] on
/// that body): normal damping, the twisting torque, and the tangential
/// force and torque in the mechanism of its state. Each body books its
/// contacts in the order of its sums.
#[inline]
pub(crate) fn book(
    mf: &mut [Vec3; MECHANISMS],
    mt: &mut [Vec3; MECHANISMS],
    r: &ContactResult,
    sign: f64,
    state: ContactState,
    (ft, tq, tw): (Vec3, Vec3, Vec3),
) {
    mf[DAMPING] += sign * r.damping * r.normal;
    mt[TWIST] += tw;
    mf[bucket(state)] += ft;
    mt[bucket(state)] += tq;
}
