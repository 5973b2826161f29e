//! Particle state, stored as struct-of-arrays.
//!
//! Each field is one `Vec` indexed by particle; the hot loops stream the
//! fields they need and nothing else.

use nalgebra::{Quaternion, Vector3};

/// 3-vector of f64, SI units.
pub type Vec3 = Vector3<f64>;

// `flat` relies on this: a `Vec3` is its three numbers, nothing else.
const _: () = assert!(std::mem::size_of::<Vec3>() == 24 && std::mem::align_of::<Vec3>() == 8);

/// The numbers of `v`, three a vector (x, y, z of `v[0]`, then of `v[1]` …).
pub fn flat(v: &[Vec3]) -> &[f64] {
    // SAFETY: a Vec3 is [f64; 3] in memory (nalgebra's column storage,
    // `#[repr(C)]`; size and alignment checked above).
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const f64, 3 * v.len()) }
}

/// [`flat`], writable.
pub fn flat_mut(v: &mut [Vec3]) -> &mut [f64] {
    // SAFETY: as `flat`; the borrow of `v` is handed on.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr() as *mut f64, 3 * v.len()) }
}

/// All particles of a world. Spheres: orientation is tracked and written
/// out, but does not feed back into the forces.
#[derive(Debug, Clone, Default)]
pub struct Particles {
    /// Centre positions r_i, m.
    pub position: Vec<Vec3>,
    /// Velocities v_i, m/s.
    pub velocity: Vec<Vec3>,
    /// Angular velocities ω_i (space frame), rad/s.
    pub angular_velocity: Vec<Vec3>,
    /// Orientations as unit quaternions (space ← body).
    pub orientation: Vec<Quaternion<f64>>,
    /// Radii R_i, m.
    pub radius: Vec<f64>,
    /// Masses m_i = (4/3)π R³ ρ, kg.
    pub mass: Vec<f64>,
    /// Moments of inertia I_i = (2/5) m_i R_i², kg m².
    pub inertia: Vec<f64>,
    /// Index of each particle's material in `World::materials`.
    pub material: Vec<u16>,
    /// Net force of the last evaluation, N.
    pub force: Vec<Vec3>,
    /// Net torque of the last evaluation, N m.
    pub torque: Vec<Vec3>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Adds a sphere at rest orientation.
    pub fn push(
        &mut self,
        position: Vec3,
        velocity: Vec3,
        angular_velocity: Vec3,
        radius: f64,
        density: f64,
        material: u16,
    ) {
        let mass = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3) * density;
        self.position.push(position);
        self.velocity.push(velocity);
        self.angular_velocity.push(angular_velocity);
        self.orientation.push(Quaternion::identity());
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia.push(0.4 * mass * radius * radius);
        self.material.push(material);
        self.force.push(Vec3::zeros());
        self.torque.push(Vec3::zeros());
    }

    /// Largest radius, m (0 when empty).
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }

    /// Total solid volume Σ (4/3)π R³, m³ (overlaps not subtracted).
    pub fn solid_volume(&self) -> f64 {
        self.radius
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
            .sum()
    }
}

/// Each vector's components as bits, for comparing two runs bit for bit.
pub fn bits(v: &[Vec3]) -> Vec<[u64; 3]> {
    v.iter()
        .map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
        .collect()
}
