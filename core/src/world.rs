//! The world: owned state of a simulation (particles, materials, walls,
//! contact law, per-contact history, the energy ledger). Scratch buffers
//! live in [`crate::step::Stepper`], not here.

use crate::contact::{ContactLaw, ContactState};
use crate::material::{effective_modulus, indentation_share, Material};
use crate::neighbours::VerletList;
use crate::particles::{Particles, Vec3};
use crate::walls::Wall;

/// Translation integrator (§I1). Orientation always uses Omelyan's
/// quaternion leap-frog (§I2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    /// Velocity Verlet, 2nd order.
    Verlet,
    /// Position-extended Forest–Ruth-like (Omelyan, Mryglod & Folk 2002), 4th order.
    Pefrl,
}

/// The energy ledger (§O): what every dissipative mechanism and every moving
/// wall has done since the start. All in J.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Ledger {
    /// Work dissipated by normal damping (eq. 1).
    pub normal_damping: f64,
    /// Work done by static friction (eq. 7; ideally ~0: a holding contact does not slip).
    pub static_friction: f64,
    /// Work dissipated while rolling (eqs. 5–6).
    pub rolling: f64,
    /// Work dissipated by sliding friction (eqs. 3–4).
    pub sliding: f64,
    /// Work dissipated by the twisting torque (eq. 2).
    pub twist: f64,
    /// Work done on the particles by moving walls.
    pub wall_work: f64,
}

impl Ledger {
    /// Total dissipated work, J.
    pub fn dissipated(&self) -> f64 {
        self.normal_damping + self.static_friction + self.rolling + self.sliding + self.twist
    }
}

/// Where the particles are held, for void ratio and pressures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderContainer {
    pub axis_x: f64,
    pub axis_y: f64,
    pub radius: f64,
    pub floor_z: f64,
    /// Index of the floor wall in `World::walls`.
    pub floor: usize,
    /// Index of the side wall.
    pub side: usize,
    /// Index of the piston, if any.
    pub piston: Option<usize>,
}

/// Everything a simulation owns.
#[derive(Debug, Clone)]
pub struct World {
    pub particles: Particles,
    /// Materials of particles and walls (indexed by `u16`).
    pub materials: Vec<Material>,
    /// E* for each ordered pair of materials, row-major.
    pub effective_modulus: Vec<f64>,
    /// The part of a pair's overlap taken by the first material of each
    /// ordered pair ([`indentation_share`]), row-major.
    pub indentation_share: Vec<f64>,
    pub walls: Vec<Wall>,
    pub law: ContactLaw,
    /// Gravitational acceleration g, m/s².
    pub gravity: Vec3,
    pub dt: f64,
    pub integrator: Integrator,
    /// Simulated time, s.
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    pub neighbours: VerletList,
    /// State of each candidate pair of `neighbours.pairs`.
    pub pair_state: Vec<ContactState>,
    /// Tangential force (or, for `hertz_history`, spring ξ) on i of each
    /// candidate pair at the last evaluation (world frame): the warm start
    /// of the next. Apart from the moments (`pair_moment`), so that a law
    /// without them streams half the bytes a pair.
    pub pair_history: Vec<Vec3>,
    /// Rolling and twisting moment on i of each candidate pair at the last
    /// evaluation (world frame), or empty: a stage whose law has none
    /// (`fused`) keeps none (24 bytes a candidate pair less), and the others
    /// start from zero moments then ([`World::keep_pair_moments`]).
    pub pair_moment: Vec<Vec3>,
    /// State of each particle–wall contact, `[particle * walls + wall]`.
    pub wall_state: Vec<ContactState>,
    /// Tangential force and moment of each particle–wall contact.
    pub wall_history: Vec<[Vec3; 2]>,
    pub ledger: Ledger,
    /// Keep the energy ledger (costs per-particle work accumulators).
    pub ledger_enabled: bool,
    /// Advance the orientations (§I2). Nothing in the dynamics reads them
    /// (spheres), so a driver that writes none may switch it off (§P3);
    /// they then stay where they were.
    pub track_orientation: bool,
    /// Largest overlap allowed, as a fraction of the smaller radius (§S).
    pub max_overlap_fraction: f64,
    pub container: Option<CylinderContainer>,
    /// Height of zero gravitational potential without a container, m: the
    /// lowest particle bottom when the run is primed, then fixed (a
    /// reference that followed the particles would move the potential
    /// energy by M g h whenever a grain dips into the floor).
    pub potential_zero_z: Option<f64>,
}

impl World {
    /// A world with no particles or walls yet.
    pub fn new(
        materials: Vec<Material>,
        law: ContactLaw,
        gravity: Vec3,
        dt: f64,
        integrator: Integrator,
        skin: f64,
    ) -> Self {
        let n = materials.len();
        let mut table = vec![0.0; n * n];
        let mut share = vec![0.0; n * n];
        for a in 0..n {
            for b in 0..n {
                table[a * n + b] = effective_modulus(&materials[a], &materials[b]);
                share[a * n + b] = indentation_share(&materials[a], &materials[b]);
            }
        }
        World {
            particles: Particles::default(),
            materials,
            effective_modulus: table,
            indentation_share: share,
            walls: Vec::new(),
            law,
            gravity,
            dt,
            integrator,
            time: 0.0,
            step: 0,
            neighbours: VerletList::new(skin),
            pair_state: Vec::new(),
            pair_history: Vec::new(),
            pair_moment: Vec::new(),
            wall_state: Vec::new(),
            wall_history: Vec::new(),
            ledger: Ledger::default(),
            ledger_enabled: true,
            track_orientation: true,
            max_overlap_fraction: 0.05,
            container: None,
            potential_zero_z: None,
        }
    }

    /// Rebuilds the neighbours when some particle has moved half the skin
    /// ([`VerletList::needs_rebuild`]); each pair's contact state and
    /// history follow it to the new list, a new pair starts open.
    pub fn refresh_neighbours(&mut self) {
        if self.particles.len() >= 2 && self.neighbours.needs_rebuild(&self.particles.position) {
            self.rebuild_neighbours();
        }
    }

    /// [`Self::refresh_neighbours`], and in the same sweep over the
    /// positions whether some particle is farther than √`limit` from its
    /// place in `other` (one a particle): true also when the neighbours
    /// were rebuilt or `other` does not fit.
    pub(crate) fn refresh_neighbours_or_moved(&mut self, other: &[Vec3], limit: f64) -> bool {
        if self.particles.len() < 2 {
            return true;
        }
        let [rebuild, moved] = self
            .neighbours
            .needs_rebuild_or_moved(&self.particles.position, other, limit);
        if rebuild {
            self.rebuild_neighbours();
        }
        moved
    }

    /// Rebuilds the neighbours; contact state and history follow their pairs.
    fn rebuild_neighbours(&mut self) {
        let map = self
            .neighbours
            .rebuild(&self.particles.position, &self.particles.radius);
        let (old_state, old_hist, old_moment) = (
            std::mem::take(&mut self.pair_state),
            std::mem::take(&mut self.pair_history),
            std::mem::take(&mut self.pair_moment),
        );
        self.pair_state = map
            .iter()
            .map(|m| m.map_or(ContactState::Open, |k| old_state[k as usize]))
            .collect();
        let follow = |old: &[Vec3]| {
            map.iter()
                .map(|m| m.map_or(Vec3::zeros(), |k| old[k as usize]))
                .collect()
        };
        self.pair_history = follow(&old_hist);
        if !old_moment.is_empty() {
            self.pair_moment = follow(&old_moment);
        }
    }

    /// One moment a candidate pair, zero where none was kept (see
    /// `pair_moment`): for the stages whose law has moments or reads them.
    pub fn keep_pair_moments(&mut self) {
        if self.pair_moment.len() != self.pair_history.len() {
            assert!(self.pair_moment.is_empty(), "pair moments for other pairs");
            self.pair_moment = vec![Vec3::zeros(); self.pair_history.len()];
        }
    }

    /// E* of materials `a` and `b`, Pa.
    #[inline]
    pub fn e_star(&self, a: u16, b: u16) -> f64 {
        self.effective_modulus[a as usize * self.materials.len() + b as usize]
    }

    /// The part of a pair's overlap taken by material `a` against `b`.
    #[inline]
    pub fn indentation_share(&self, a: u16, b: u16) -> f64 {
        self.indentation_share[a as usize * self.materials.len() + b as usize]
    }

    /// Translational kinetic energy Σ ½ m v², J.
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        p.velocity
            .iter()
            .zip(&p.mass)
            .map(|(v, m)| 0.5 * m * v.norm_squared())
            .sum()
    }

    /// Rotational kinetic energy Σ ½ I ω², J.
    pub fn rotational_energy(&self) -> f64 {
        let p = &self.particles;
        p.angular_velocity
            .iter()
            .zip(&p.inertia)
            .map(|(w, i)| 0.5 * i * w.norm_squared())
            .sum()
    }

    /// Gravitational potential energy −Σ m g·r, J.
    pub fn potential_energy(&self) -> f64 {
        let p = &self.particles;
        p.position
            .iter()
            .zip(&p.mass)
            .map(|(x, m)| -m * self.gravity.dot(x))
            .sum()
    }

    /// Linear momentum Σ m v, kg m/s.
    pub fn momentum(&self) -> Vec3 {
        let p = &self.particles;
        p.velocity
            .iter()
            .zip(&p.mass)
            .fold(Vec3::zeros(), |s, (v, m)| s + *m * v)
    }

    /// Angular momentum about the origin Σ (r × m v + I ω), kg m²/s.
    pub fn angular_momentum(&self) -> Vec3 {
        let p = &self.particles;
        (0..p.len()).fold(Vec3::zeros(), |s, i| {
            s + p.position[i].cross(&(p.mass[i] * p.velocity[i])) + p.inertia[i] * p.angular_velocity[i]
        })
    }
}
