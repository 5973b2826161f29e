//! PEFRL, the position-extended Forest–Ruth-like 4th-order splitting of
//! Omelyan, Mryglod & Folk (Comput. Phys. Commun. 146, 188, 2002), eq. 20:
//!
//! drift ξh, kick (1−2λ)h/2, drift χh, kick λh, drift (1−2(χ+ξ))h,
//! kick λh, drift χh, kick (1−2λ)h/2, drift ξh,
//!
//! ξ = 0.1786178958448091, λ = −0.2123418310626054, χ = −0.06626458266981849.
//! Four force evaluations per step. λ < 0: two of the kicks go backwards.
//!
//! A splitting method composes the flows of *one* vector field; its order
//! rests on every stage evaluating the same force law F(x, v). The
//! non-smooth terms (stick constraints of eqs. 5–7, the no-reversal caps of
//! the rolling moment and of eq. 2) are written in terms of the duration
//! over which they remove a residual slip, roll or spin. That duration is
//! the step h at every stage, not the stage's own kick: aiming at the
//! stage's kick made the law depend on the sign of the kick, so that in the
//! two backward kicks the saturated rolling moment flipped to the direction
//! that stops the roll *over a backward kick* and decelerated the roll in
//! all four kicks, Σ|w_k| = 1 − 4λ = 1.849 times too strongly instead of
//! Σ w_k = 1 (billiard rolling phase, t_rest 2.39 s against 3.81 s). With h
//! the moment opposes the roll at every stage and its net impulse over the
//! step is that of a force held over h, as in velocity Verlet.

use crate::error::Result;
use crate::forces::Forces;
use crate::world::World;

pub const XI: f64 = 0.1786178958448091;
pub const LAMBDA: f64 = -0.2123418310626054;
pub const CHI: f64 = -0.06626458266981849;

/// One step of length `world.dt`.
pub fn step(world: &mut World, forces: &mut Forces) -> Result<()> {
    let h = world.dt;
    let outer = 0.5 * (1.0 - 2.0 * LAMBDA) * h;
    let inner = LAMBDA * h;
    super::drift(world, forces, XI * h);
    forces.evaluate(world, h)?;
    super::kick(world, forces, outer);
    super::drift(world, forces, CHI * h);
    forces.evaluate(world, h)?;
    super::kick(world, forces, inner);
    super::drift(world, forces, (1.0 - 2.0 * (CHI + XI)) * h);
    forces.evaluate(world, h)?;
    super::kick(world, forces, inner);
    super::drift(world, forces, CHI * h);
    forces.evaluate(world, h)?;
    super::kick(world, forces, outer);
    super::drift(world, forces, XI * h);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_sum_to_one() {
        assert!((2.0 * XI + 2.0 * CHI + (1.0 - 2.0 * (CHI + XI)) - 1.0).abs() < 1e-15);
        assert!((2.0 * 0.5 * (1.0 - 2.0 * LAMBDA) + 2.0 * LAMBDA - 1.0).abs() < 1e-15);
    }
}
