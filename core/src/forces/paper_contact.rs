//! One contact of the paper's law (Oquendo & Muñoz 2008) as a record:
//! the normal force and torque of eqs. 1–2 and the tangential solve of eqs.
//! 3–7 from the terms of [`crate::contact`], for a pair or a particle–wall
//! contact. The reference stage and the paper's stage both assemble their
//! contacts with these.

use crate::contact::normal_torque::{Twist, TwistInput};
use crate::contact::oquendo_munoz_2008::{OquendoMunoz2008, TangentialInput, TangentialPart};
use crate::contact::static_friction::TangentialCompliance;
use crate::contact::ContactState;
use crate::particles::Vec3;
use crate::world::World;

use super::records::{BodyScratch, BodyTerms, ContactResult};

/// Eq. 1–2 for pair (i, j).
#[inline]
pub(crate) fn pair_normal(w: &World, law: &OquendoMunoz2008, i: usize, j: usize) -> ContactResult {
    let p = &w.particles;
    let d = p.position[i] - p.position[j];
    let reach = p.radius[i] + p.radius[j];
    let dist2 = d.norm_squared();
    if dist2 >= reach * reach {
        return ContactResult {
            overlap: -1.0,
            ..Default::default()
        };
    }
    pair_normal_terms(law, &PairNormalInput::of(w, i, j, d, dist2, reach))
}

/// What eq. 1 reads of a touching pair (i, j), gathered from its bodies.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct PairNormalInput {
    /// x_i − x_j, m, and its square norm, m².
    pub d: Vec3,
    pub dist2: f64,
    /// R_i + R_j, m.
    pub reach: f64,
    /// R_i, R_j, m.
    pub radius: [f64; 2],
    /// m_i, m_j, kg.
    pub mass: [f64; 2],
    /// E* of the pair's materials, Pa.
    pub e_star: f64,
    /// The shares s_ij, s_ji of the overlap taken by i and by j.
    pub share: [f64; 2],
    /// v_i − v_j, m/s.
    pub dv: Vec3,
}

impl PairNormalInput {
    #[inline(always)]
    pub(crate) fn of(w: &World, i: usize, j: usize, d: Vec3, dist2: f64, reach: f64) -> Self {
        let p = &w.particles;
        let (a, b) = (p.material[i], p.material[j]);
        PairNormalInput {
            d,
            dist2,
            reach,
            radius: [p.radius[i], p.radius[j]],
            mass: [p.mass[i], p.mass[j]],
            e_star: w.e_star(a, b),
            share: [w.indentation_share(a, b), w.indentation_share(b, a)],
            dv: p.velocity[i] - p.velocity[j],
        }
    }
}

/// Eq. 1 of a touching pair, and its record's geometry: branch-free, so that
/// a loop of pairs compiles to SIMD code.
#[inline(always)]
pub(crate) fn pair_normal_terms(law: &OquendoMunoz2008, c: &PairNormalInput) -> ContactResult {
    let dist = c.dist2.sqrt();
    let h = c.reach - dist;
    let normal = c.d / dist;
    let [ri, rj] = c.radius;
    let [mi, mj] = c.mass;
    let r_star = ri * rj / c.reach;
    let m_ij = mi * mj / (mi + mj);
    let k = crate::contact::normal_force::hertz_stiffness(c.e_star, r_star);
    let vn = c.dv.dot(&normal);
    let part = law.normal(k, h, m_ij, vn);
    ContactResult {
        normal,
        overlap: h,
        elastic: part.force.elastic,
        damping: part.force.damping,
        energy: part.energy,
        // Each sphere's lever reaches the one contact point (docs/model.md).
        lever_i: ri - c.share[0] * h,
        lever_j: rj - c.share[1] * h,
        state: ContactState::Sliding,
        ..Default::default()
    }
}

/// Eq. 1–2 for particle i against wall `wi`.
#[inline]
pub(crate) fn wall_normal(w: &World, law: &OquendoMunoz2008, i: usize, wi: usize) -> ContactResult {
    let p = &w.particles;
    let wall = &w.walls[wi];
    let Some(c) = wall.touch(&p.position[i], p.radius[i], 0.0) else {
        return ContactResult {
            overlap: -1.0,
            ..Default::default()
        };
    };
    if c.overlap <= 0.0 {
        return ContactResult {
            overlap: -1.0,
            ..Default::default()
        };
    }
    let k = crate::contact::normal_force::hertz_stiffness(w.e_star(p.material[i], wall.material), p.radius[i]);
    let vn = (p.velocity[i] - wall.velocity).dot(&c.normal);
    let part = law.normal(k, c.overlap, p.mass[i], vn);
    ContactResult {
        normal: c.normal,
        overlap: c.overlap,
        elastic: part.force.elastic,
        damping: part.force.damping,
        energy: part.energy,
        lever_i: p.radius[i] - c.overlap,
        lever_j: 0.0,
        state: ContactState::Sliding,
        ..Default::default()
    }
}

#[inline]
pub(super) fn tangent(v: Vec3, n: &Vec3) -> Vec3 {
    v - v.dot(n) * n
}

/// What eqs. 2–7 need of one touching contact (pair or wall), gathered
/// from its bodies: the twist's terms, and the tangential kinematics before
/// the kick (the rates still to remove are formed in [`solve`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ContactInputs {
    /// m_ij (m_i for a wall), kg, as m_i m_j and m_i + m_j (m_i and 1):
    /// [`solve`] divides, so that the division is one of its SIMD lanes.
    pub reduced_mass: [f64; 2],
    /// h, m.
    pub overlap: f64,
    /// R* (R_i for a wall), m, as R_i R_j and R_i + R_j (R_i and 1).
    pub reduced_radius: [f64; 2],
    /// ω_i − ω_j (ω_i for a wall), rad/s.
    pub spin: Vec3,
    /// k_tw = n_i/I_i + n_j/I_j, 1/(kg m²).
    pub split_inverse_inertia: f64,
    /// Rate of the contact-point slip (`t.slip`) under the warm-started loads, m/s².
    pub slip_rate: Vec3,
    /// Relative roll in the tangent plane, rad/s.
    pub roll: Vec3,
    /// Its rate under the warm-started loads, rad/s².
    pub roll_rate: Vec3,
    /// R'* (R'_i for a wall), m, as R'_i R'_j and R'_i + R'_j (R'_i and 1).
    pub roll_lever: [f64; 2],
    /// The tangential input, `b_slip`, `b_roll` and `roll_lever` still zero.
    pub t: TangentialInput,
}

/// Eqs. 2–7 of one contact: the twisting torque and the tangential part,
/// `kick` the duration of the coming kick. Branch-free (its terms are
/// selects), so that a loop of contacts compiles to SIMD code.
#[inline(always)]
pub(crate) fn solve(law: &OquendoMunoz2008, c: &ContactInputs, kick: f64) -> (Twist, TangentialPart) {
    let input = TwistInput {
        reduced_mass: c.reduced_mass[0] / c.reduced_mass[1],
        overlap: c.overlap,
        reduced_radius: c.reduced_radius[0] / c.reduced_radius[1],
        relative_spin: c.spin,
        normal: c.t.normal,
        split_inverse_inertia: c.split_inverse_inertia,
        kick,
    };
    let twist = law.twist(&input, c.t.normal_force);
    let t = law.tangential(&TangentialInput {
        b_slip: -c.slip_rate - c.t.slip / kick,
        b_roll: -c.roll_rate - c.roll / kick,
        roll_lever: c.roll_lever[0] / c.roll_lever[1],
        ..c.t
    });
    (twist, t)
}

/// Writes [`solve`]'s result into a contact's record: the tangential part
/// only where the law has friction (else the record keeps its zeros).
#[inline(always)]
pub(crate) fn write(law: &OquendoMunoz2008, out: &mut ContactResult, twist: &Twist, t: &TangentialPart) {
    (out.twist, out.twist_capped) = (twist.torque, twist.capped);
    if law.has_friction() {
        out.tangential = t.force;
        out.moment = t.moment;
        out.state = t.state;
    }
}

/// The inputs of eqs. 2–7 for pair (i, j): `body` holds each particle's
/// loads including the warm-started tangential forces of all its contacts
/// (this one's too), so the stick solution is an increment on this
/// contact's warm start.
#[inline(always)]
pub(crate) fn pair_inputs(
    w: &World,
    i: usize,
    j: usize,
    out: &ContactResult,
    previous: ContactState,
    body: &[BodyScratch],
) -> ContactInputs {
    inputs_of(&ContactBodies::pair(w, i, j, body), out, previous)
}

/// The inputs of eqs. 2–7 for particle i against wall `wi`: the same
/// formula as a pair's, the wall a body j of infinite mass and radius that
/// neither turns nor accelerates; `body` as in [`pair_inputs`].
#[inline(always)]
pub(crate) fn wall_inputs(
    w: &World,
    i: usize,
    wi: usize,
    out: &ContactResult,
    previous: ContactState,
    body: &[BodyScratch],
) -> ContactInputs {
    inputs_of(&ContactBodies::wall(w, i, wi, body), out, previous)
}

/// What eqs. 2–7 read of a contact's two bodies; for a wall, j is the
/// wall: no spin, no acceleration, no split inverse mass or inertia, and
/// `wall` set, which makes m_ij = m_i, R* = R_i and R'* = R'_i (the limits
/// of infinite m_j, R_j) and keeps the wall's order of rounding.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ContactBodies {
    /// ω_i, ω_j, rad/s.
    pub omega: [Vec3; 2],
    /// v_i − v_j, m/s.
    pub dv: Vec3,
    pub mass: [f64; 2],
    pub radius: [f64; 2],
    pub terms: [BodyTerms; 2],
    pub wall: bool,
}

impl ContactBodies {
    #[inline(always)]
    pub(crate) fn pair(w: &World, i: usize, j: usize, body: &[BodyScratch]) -> Self {
        let p = &w.particles;
        ContactBodies {
            omega: [p.angular_velocity[i], p.angular_velocity[j]],
            dv: p.velocity[i] - p.velocity[j],
            mass: [p.mass[i], p.mass[j]],
            radius: [p.radius[i], p.radius[j]],
            terms: [body[i].derived, body[j].derived],
            wall: false,
        }
    }

    #[inline(always)]
    pub(crate) fn wall(w: &World, i: usize, wi: usize, body: &[BodyScratch]) -> Self {
        let p = &w.particles;
        ContactBodies {
            omega: [p.angular_velocity[i], Vec3::zeros()],
            dv: p.velocity[i] - w.walls[wi].velocity,
            mass: [p.mass[i], 0.0],
            radius: [p.radius[i], 0.0],
            terms: [body[i].derived, BodyTerms::default()],
            wall: true,
        }
    }
}

/// [`pair_inputs`] and [`wall_inputs`] from the gathered bodies:
/// branch-free (the wall's limits are selects).
#[inline(always)]
pub(crate) fn inputs_of(b: &ContactBodies, out: &ContactResult, previous: ContactState) -> ContactInputs {
    let n = out.normal;
    let (li, lj) = (out.lever_i, out.lever_j);
    let [bi, bj] = &b.terms;
    let [omega_i, omega_j] = b.omega;
    let spin = omega_i - omega_j;
    let vrel = b.dv;
    let (ai, aj) = (bi.accel, bj.accel);
    let (alpha_i, alpha_j) = (bi.alpha, bj.alpha);
    let [mi, mj] = b.mass;
    let [ri, rj] = b.radius;
    // x y / (x + y), as a numerator and a denominator; x / 1 for a wall.
    let reduced = |x: f64, y: f64| if b.wall { [x, 1.0] } else { [x * y, x + y] };
    // (l_i x_i + l_j x_j) × n̂ of the two bodies' spins or angular
    // accelerations; l_i (x_i × n̂) for a wall, in that order, as a wall
    // contact has always been rounded.
    let levered = |xi: Vec3, xj: Vec3| {
        if b.wall {
            li * xi.cross(&n)
        } else {
            (li * xi + lj * xj).cross(&n)
        }
    };
    ContactInputs {
        reduced_mass: reduced(mi, mj),
        overlap: out.overlap,
        reduced_radius: reduced(ri, rj),
        roll_lever: reduced(li, lj),
        spin,
        split_inverse_inertia: bi.split_inv_inertia + bj.split_inv_inertia,
        slip_rate: tangent(ai - aj - levered(alpha_i, alpha_j), &n),
        roll: tangent(spin, &n),
        roll_rate: tangent(alpha_i - alpha_j, &n),
        t: TangentialInput {
            normal: n,
            normal_force: out.elastic + out.damping,
            slip: tangent(vrel - levered(omega_i, omega_j), &n),
            b_slip: Vec3::zeros(),
            b_roll: Vec3::zeros(),
            warm_force: out.tangential,
            warm_moment: out.moment,
            roll_lever: 0.0,
            compliance: TangentialCompliance::new(
                bi.split_inv_mass,
                bi.split_inv_inertia,
                li,
                bj.split_inv_mass,
                bj.split_inv_inertia,
                lj,
            ),
            previous,
        },
    }
}
