//! Scene files (§G3): JSON, `deny_unknown_fields`, a `version` field, SI
//! units in every field's doc. `granudem schema` prints the JSON Schema
//! derived from these types.
//!
//! Building a scene validates every field and names the offending one in
//! its error (exit code 2): negative radii, ν outside (−1, 0.5), μ < 0,
//! overlapping explicit particles, a piston outside the container, a time
//! step above the safe limit (unless `time.force_dt`).

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::contact::cundall_strack_1979::CundallStrack;
use crate::contact::hertz_mindlin_liggghts::beta_from_restitution;
use crate::contact::hertz_mindlin_liggghts::LiggghtsHertz;
use crate::contact::normal_force::OquendoMunozNormal;
use crate::contact::rolling_cdt_ai_2011::Cdt;
use crate::contact::rolling_sds_luding_2008::Sds;
use crate::contact::{ContactLaw, HertzHistory, OquendoMunoz2008};
use crate::contact::{NormalChoice, RollingChoice, TangentialChoice, TermsLaw};
use crate::error::{Error, Result};
use crate::material::Material;
use crate::observe::RestCriterion;
use crate::particles::Vec3;
use crate::rng::SplitMix64;
use crate::sources;
use crate::timestep;
use crate::walls::{Wall, WallShape};
use crate::world::{CylinderContainer, Integrator, World};

/// The scene format version this build reads.
pub const VERSION: u32 = 1;

/// A simulation scene.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Format version; must be 1.
    pub version: u32,
    /// Short name, used in outputs.
    #[serde(default)]
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Named materials (E in Pa, ν, ρ in kg/m³), referred to by particles and walls.
    pub materials: BTreeMap<String, Material>,
    /// The contact law and its parameters.
    pub contact: ContactSpec,
    /// Gravitational acceleration g, m/s². Default [0, 0, −9.81].
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// A vertical cylinder with a floor (and optionally a piston): the
    /// paper's container. Creates walls `floor`, `side` (and `piston`), and
    /// enables void ratio and wall pressures.
    #[serde(default)]
    pub container: Option<ContainerSpec>,
    /// Further walls.
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// Particle groups, inserted in order.
    pub particles: Vec<ParticleGroup>,
    /// Time stepping.
    pub time: TimeSpec,
    /// What is written and how often.
    #[serde(default)]
    pub output: OutputSpec,
    /// Stability limits (§S).
    #[serde(default)]
    pub limits: LimitsSpec,
    /// Seed of every random draw of the scene (insertion, jitter). Default 1.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Verlet-list skin, m. Default: 0.2 × the smallest diameter.
    #[serde(default)]
    pub neighbour_skin: Option<f64>,
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}
fn default_seed() -> u64 {
    1
}
fn default_true() -> bool {
    true
}

/// The contact law (§M), chosen by `law`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "law", rename_all = "snake_case", deny_unknown_fields)]
pub enum ContactSpec {
    /// Oquendo & Muñoz (2008), eqs. 1–7.
    #[serde(rename = "oquendo_munoz_2008")]
    OquendoMunoz2008 {
        /// Normal damping γn of eq. 1, m^{-1/2} s^{-1} (≥ 0). LAMMPS
        /// `damping viscoelastic` η0 corresponds to γn = η0 √R*.
        gamma_n: f64,
        /// Sliding friction coefficient μk (≥ 0), eq. 3.
        #[serde(default)]
        mu_k: f64,
        /// Static friction coefficient μs (≥ μk), eq. 7.
        #[serde(default)]
        mu_s: f64,
        /// Tangent of the rolling angle, tanθr (≥ 0), eqs. 5–6.
        #[serde(default)]
        tan_theta_r: f64,
        /// Apply the normal (twisting) torque of eq. 2. Default true.
        #[serde(default = "default_true")]
        normal_torque: bool,
        /// Bound eq. 2's torque by the torsional friction of the contact
        /// disc, (3π/16) μk √(R* h) |F^n| (Lubkin 1951); eq. 2 as printed has
        /// no such bound. Default false.
        #[serde(default)]
        torsional_friction: bool,
        /// Clamp the total normal force at zero (no attraction). Default true.
        /// LAMMPS `limit_damping` ⇔ true; LAMMPS default ⇔ false.
        #[serde(default = "default_true")]
        clamp: bool,
    },
    /// Peer-compatible law (SPEC §M9), as LIGGGHTS-PUBLIC 3.8.0 `model hertz
    /// tangential history rolling_friction cdt`: Hertz k_n = 4/3 E*√(R*h) with
    /// damping γ_n = −2√(5/6)β√(2E*√(R*h) m*), β = ln e/√(ln²e+π²);
    /// Cundall–Strack spring k_t = 8G*√(R*h) with history and Coulomb cap
    /// μ|F^n|, G* = 1/(2(2−ν_i)(1+ν_i)/E_i + 2(2−ν_j)(1+ν_j)/E_j); tangential
    /// damping γ_t = −2√(5/6)β√(8G*√(R*h) m*) while sticking; cdt rolling
    /// torque μr R* k_n h opposing ω_i − ω_j. Walls enter E* and G* with their
    /// own material and R* = R, m* = m, like LIGGGHTS primitive walls.
    /// The history advances by the time drifted since the last evaluation.
    #[serde(rename = "hertz_history")]
    HertzHistory {
        /// Coefficient of normal restitution e, dimensionless, in (0, 1]
        /// (LIGGGHTS `coefficientRestitution`; 1: no normal damping).
        restitution: f64,
        /// Coulomb friction coefficient μ of particle–particle contacts (≥ 0;
        /// 0: no tangential force). Default 0.
        #[serde(default)]
        mu: f64,
        /// μ of particle–wall contacts (≥ 0). Default: `mu`.
        #[serde(default)]
        mu_wall: Option<f64>,
        /// cdt rolling friction coefficient μr of particle–particle contacts,
        /// dimensionless (≥ 0; 0: off). Default 0.
        #[serde(default)]
        mu_r: f64,
        /// μr of particle–wall contacts (≥ 0). Default: `mu_r`.
        #[serde(default)]
        mu_r_wall: Option<f64>,
        /// Tangential damping −γ_t v_t while the spring sticks, outside the
        /// Coulomb check (LIGGGHTS `tangential_damping`). Default true.
        #[serde(default = "default_true")]
        tangential_damping: bool,
        /// Clamp the total normal force at zero (LIGGGHTS `limitForce`). Default false.
        #[serde(default)]
        limit_force: bool,
    },
    /// A law composed of terms, one per role, as LIGGGHTS composes its
    /// models (`contact::terms`): a normal force, optionally a tangential
    /// spring and a rolling torque, each term with its own parameters.
    /// For example the paper's eq. 1 with a Cundall–Strack spring:
    /// `{"law": "terms", "normal": {"term": "oquendo_munoz_2008",
    /// "gamma_n": 1e6}, "tangential": {"term": "cundall_strack_1979",
    /// "mu": 0.3}}`.
    Terms {
        /// The normal force.
        normal: NormalTermSpec,
        /// The tangential force. Default: none (frictionless).
        #[serde(default)]
        tangential: Option<TangentialTermSpec>,
        /// The rolling resistance. Default: none.
        #[serde(default)]
        rolling: Option<RollingTermSpec>,
    },
}

/// A normal term of a composed law, chosen by `term`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "term", deny_unknown_fields)]
pub enum NormalTermSpec {
    /// The paper's eq. 1: Hertz force with √h damping, the paper's contact
    /// point (levers R − s h).
    #[serde(rename = "oquendo_munoz_2008")]
    OquendoMunoz2008 {
        /// Normal damping γn, m^{-1/2} s^{-1} (≥ 0).
        gamma_n: f64,
        /// Clamp the total normal force at zero. Default true.
        #[serde(default = "default_true")]
        clamp: bool,
    },
    /// LIGGGHTS `model hertz`: damping from a restitution coefficient,
    /// levers R − h/2.
    #[serde(rename = "liggghts_hertz")]
    LiggghtsHertz {
        /// Coefficient of normal restitution e, in (0, 1].
        restitution: f64,
        /// Clamp the total normal force at zero (`limitForce`). Default false.
        #[serde(default)]
        limit_force: bool,
    },
}

/// A tangential term of a composed law, chosen by `term`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "term", deny_unknown_fields)]
pub enum TangentialTermSpec {
    /// Cundall–Strack spring with history, Mindlin's k_t = 8G*√(R*h), Coulomb
    /// cap μ|F^n|.
    #[serde(rename = "cundall_strack_1979")]
    CundallStrack1979 {
        /// Coulomb coefficient μ of particle–particle contacts (≥ 0).
        mu: f64,
        /// μ of particle–wall contacts (≥ 0). Default: `mu`.
        #[serde(default)]
        mu_wall: Option<f64>,
        /// Tangential damping −γ_t v_t while the spring sticks, γ_t =
        /// −2√(5/6)β√(k_t m*) with β of this restitution coefficient, in (0,
        /// 1] (LIGGGHTS `tangential_damping`). Default: none.
        #[serde(default)]
        damping_restitution: Option<f64>,
    },
}

/// A rolling term of a composed law, chosen by `term`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "term", deny_unknown_fields)]
pub enum RollingTermSpec {
    /// Constant directional torque μr R* k_n h (LIGGGHTS `rolling_friction cdt`).
    #[serde(rename = "cdt_ai_2011")]
    CdtAi2011 {
        /// μr of particle–particle contacts (≥ 0).
        mu_r: f64,
        /// μr of particle–wall contacts (≥ 0). Default: `mu_r`.
        #[serde(default)]
        mu_r_wall: Option<f64>,
    },
    /// Spring–dashpot–slider with a rolling history (LAMMPS `rolling sds`):
    /// torque R* n̂ × F_roll, |F_roll| ≤ μ_roll |F^n|.
    #[serde(rename = "sds_luding_2008")]
    SdsLuding2008 {
        /// Rolling stiffness k_roll, N/m (> 0).
        k_roll: f64,
        /// Rolling damping γ_roll, N s/m (≥ 0). Default 0.
        #[serde(default)]
        gamma_roll: f64,
        /// Rolling friction coefficient μ_roll (≥ 0).
        mu_roll: f64,
    },
}

/// A restitution coefficient in (0, 1], or an error naming `field`.
fn restitution(field: &str, e: f64) -> Result<f64> {
    if e.is_finite() && e > 0.0 && e <= 1.0 {
        Ok(e)
    } else {
        Err(Error::input(
            field,
            e,
            "the coefficient of restitution must lie in (0, 1]",
        ))
    }
}

impl NormalTermSpec {
    fn term(&self) -> Result<NormalChoice> {
        Ok(match *self {
            NormalTermSpec::OquendoMunoz2008 { gamma_n, clamp } => {
                finite_nonneg("contact.normal.gamma_n", gamma_n)?;
                NormalChoice::OquendoMunoz2008(OquendoMunozNormal { gamma_n, clamp })
            }
            NormalTermSpec::LiggghtsHertz {
                restitution: e,
                limit_force,
            } => NormalChoice::LiggghtsHertz(LiggghtsHertz {
                beta: beta_from_restitution(restitution("contact.normal.restitution", e)?),
                limit_force,
            }),
        })
    }
}

impl TangentialTermSpec {
    fn term(&self) -> Result<TangentialChoice> {
        Ok(match *self {
            TangentialTermSpec::CundallStrack1979 {
                mu,
                mu_wall,
                damping_restitution,
            } => {
                finite_nonneg("contact.tangential.mu", mu)?;
                let mu_wall = mu_wall.unwrap_or(mu);
                finite_nonneg("contact.tangential.mu_wall", mu_wall)?;
                let damping_beta = damping_restitution
                    .map(|e| restitution("contact.tangential.damping_restitution", e).map(beta_from_restitution))
                    .transpose()?;
                TangentialChoice::CundallStrack1979(CundallStrack {
                    mu,
                    mu_wall,
                    damping_beta,
                })
            }
        })
    }
}

impl RollingTermSpec {
    fn term(&self) -> Result<RollingChoice> {
        Ok(match *self {
            RollingTermSpec::CdtAi2011 { mu_r, mu_r_wall } => {
                finite_nonneg("contact.rolling.mu_r", mu_r)?;
                let mu_r_wall = mu_r_wall.unwrap_or(mu_r);
                finite_nonneg("contact.rolling.mu_r_wall", mu_r_wall)?;
                RollingChoice::CdtAi2011(Cdt { mu_r, mu_r_wall })
            }
            RollingTermSpec::SdsLuding2008 {
                k_roll,
                gamma_roll,
                mu_roll,
            } => {
                if !(k_roll.is_finite() && k_roll > 0.0) {
                    return Err(Error::input(
                        "contact.rolling.k_roll",
                        k_roll,
                        "must be a positive stiffness in N/m",
                    ));
                }
                finite_nonneg("contact.rolling.gamma_roll", gamma_roll)?;
                finite_nonneg("contact.rolling.mu_roll", mu_roll)?;
                RollingChoice::SdsLuding2008(Sds {
                    k_roll,
                    gamma_roll,
                    mu_roll,
                })
            }
        })
    }
}

/// Cylindrical container with a floor.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ContainerSpec {
    /// Inner radius, m (> 0).
    pub radius: f64,
    /// (x, y) of the vertical axis, m. Default [0, 0].
    #[serde(default)]
    pub axis: [f64; 2],
    /// Height of the floor, m. Default 0.
    #[serde(default)]
    pub floor_z: f64,
    /// Material of the walls. Default: the first particle group's.
    #[serde(default)]
    pub material: Option<String>,
    /// A piston closing the top.
    #[serde(default)]
    pub piston: Option<PistonSpec>,
}

/// A horizontal piston (plane facing down).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PistonSpec {
    /// Initial height, m (above the floor and every particle).
    pub z: f64,
    /// Prescribed vertical velocity, m/s (negative compresses). Default 0.
    #[serde(default)]
    pub velocity: f64,
}

/// A wall (§G1).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WallSpec {
    /// Infinite plane through `point`, `normal` pointing to the particles.
    Plane {
        name: String,
        /// A point of the plane, m.
        point: [f64; 3],
        /// Normal towards the particles (need not be unit).
        normal: [f64; 3],
        /// Material name. Default: the first particle group's.
        #[serde(default)]
        material: Option<String>,
        /// Prescribed velocity, m/s. Default 0.
        #[serde(default)]
        velocity: [f64; 3],
    },
    /// Inner wall of a vertical cylinder.
    Cylinder {
        name: String,
        /// (x, y) of the axis, m.
        #[serde(default)]
        axis: [f64; 2],
        /// Radius, m.
        radius: f64,
        #[serde(default)]
        material: Option<String>,
    },
}

/// A group of particles of one material from one source.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ParticleGroup {
    /// Material name (a key of `materials`).
    pub material: String,
    pub source: sources::SourceSpec,
}

/// Time stepping (§I).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// `verlet` (2nd order, default) or `pefrl` (4th order).
    #[serde(default)]
    pub integrator: IntegratorSpec,
    /// Time step, s. Exclusive with `dt_fraction`.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Time step as a fraction of the critical time min(T_R, t_c) (Rayleigh
    /// time, Hertz contact time at `expected_speed`). Default 0.05 when
    /// neither `dt` nor this is given.
    #[serde(default)]
    pub dt_fraction: Option<f64>,
    /// Simulated duration, s (≥ 0). With `stop_at_rest`, the longest.
    pub duration: f64,
    /// Largest impact speed to expect, m/s, for the Hertz contact time.
    /// Default: the largest of the initial speeds, √(2 g H) for the drop
    /// height H, and the piston speed.
    #[serde(default)]
    pub expected_speed: Option<f64>,
    /// Accept a time step above the safe limit. Default false.
    #[serde(default)]
    pub force_dt: bool,
    /// Stop as soon as the rest criterion of §G4 holds.
    #[serde(default)]
    pub stop_at_rest: Option<RestCriterion>,
}

/// Translation integrator.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, JsonSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorSpec {
    #[default]
    Verlet,
    Pefrl,
}

/// Output cadence.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Rows of `series.csv` over the run (approximately). Default 200.
    #[serde(default = "default_rows")]
    pub rows: u64,
    /// Quasi-random samples for the interior void ratio (0: skip). Default 20000.
    #[serde(default = "default_samples")]
    pub interior_samples: usize,
    /// Keep the energy ledger. Default true.
    #[serde(default = "default_true")]
    pub ledger: bool,
    /// Track the orientations (Omelyan's quaternion leap-frog, §I2) and
    /// write them (`particles.csv`'s qw, qx, qy, qz). Default true; false
    /// skips the update, which nothing else reads (a sphere's forces do not
    /// depend on its orientation), and leaves the columns out (§P3).
    #[serde(default = "default_true")]
    pub orientation: bool,
    /// Particles to follow (indices in insertion order, from 0): `run`
    /// writes `track.csv` (time, id, position, velocity, spin, contacts by
    /// state) at every output row, and `track.svg` (v and ω against time
    /// beside the closed form of §E1) for a tracked particle that starts on
    /// a plane under the paper's law. Default none.
    #[serde(default)]
    pub track: Vec<usize>,
    /// Write ParaView files every this many seconds of simulated time (at
    /// the first output row past each multiple; > 0): `vtk/particles_*.vtu`
    /// (position, radius, velocity, spin, contacts by state),
    /// `vtk/walls_*.vtp`, and the collections `particles.pvd`, `walls.pvd`.
    /// Default none.
    #[serde(default)]
    pub vtk: Option<f64>,
}

fn default_rows() -> u64 {
    200
}
fn default_samples() -> usize {
    20000
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            rows: default_rows(),
            interior_samples: default_samples(),
            ledger: true,
            orientation: true,
            track: Vec::new(),
            vtk: None,
        }
    }
}

/// Stability limits (§S).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    /// Largest overlap as a fraction of the smaller radius before the run
    /// stops as unstable. Default 0.05.
    #[serde(default = "default_overlap")]
    pub max_overlap_fraction: f64,
}

fn default_overlap() -> f64 {
    0.05
}

impl Default for LimitsSpec {
    fn default() -> Self {
        LimitsSpec {
            max_overlap_fraction: default_overlap(),
        }
    }
}

/// What building a scene settled on, for the summary.
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    pub dt: f64,
    pub rayleigh_time: f64,
    pub contact_time: f64,
    pub expected_speed: f64,
    pub dt_over_rayleigh: f64,
    pub dt_over_contact_time: f64,
    pub steps: u64,
}

/// A validated scene, ready to run.
pub struct Built {
    pub world: World,
    pub timing: Timing,
    pub stop_at_rest: Option<RestCriterion>,
    pub output: OutputSpec,
    /// Time spent settling `pour` sources before the run, s (wall clock).
    pub pour_seconds: f64,
}

impl Scene {
    /// Parses a scene from JSON text; unknown fields and type errors name
    /// the field by its path (e.g. `materials.grain.youngs_modulus`).
    pub fn from_json(text: &str, origin: &str) -> Result<Scene> {
        let de = &mut serde_json::Deserializer::from_str(text);
        serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let field = if path.is_empty() || path == "." {
                origin.to_string()
            } else {
                path
            };
            Error::input(field, "(as written)", e.into_inner().to_string())
        })
    }

    /// Reads and parses a scene file.
    pub fn load(path: &std::path::Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable("SCENE", path, e))?;
        let mut s = Self::from_json(&text, &path.display().to_string())?;
        if s.name.is_empty() {
            s.name = path
                .file_stem()
                .map(|x| x.to_string_lossy().into_owned())
                .unwrap_or_default();
        }
        Ok(s)
    }

    /// The contact law, validated.
    pub fn law(&self) -> Result<ContactLaw> {
        match self.contact {
            ContactSpec::OquendoMunoz2008 {
                gamma_n,
                mu_k,
                mu_s,
                tan_theta_r,
                normal_torque,
                torsional_friction,
                clamp,
            } => {
                finite_nonneg("contact.gamma_n", gamma_n)?;
                finite_nonneg("contact.mu_k", mu_k)?;
                finite_nonneg("contact.mu_s", mu_s)?;
                finite_nonneg("contact.tan_theta_r", tan_theta_r)?;
                if mu_s < mu_k {
                    return Err(Error::input(
                        "contact.mu_s",
                        mu_s,
                        format!("static friction must be at least the sliding friction mu_k = {mu_k}"),
                    ));
                }
                Ok(ContactLaw::OquendoMunoz2008(OquendoMunoz2008 {
                    gamma_n,
                    mu_k,
                    mu_s,
                    tan_theta_r,
                    normal_torque,
                    torsional_friction,
                    clamp,
                }))
            }
            ContactSpec::HertzHistory {
                restitution,
                mu,
                mu_wall,
                mu_r,
                mu_r_wall,
                tangential_damping,
                limit_force,
            } => {
                let restitution = self::restitution("contact.restitution", restitution)?;
                finite_nonneg("contact.mu", mu)?;
                finite_nonneg("contact.mu_r", mu_r)?;
                let mu_wall = mu_wall.unwrap_or(mu);
                let mu_r_wall = mu_r_wall.unwrap_or(mu_r);
                finite_nonneg("contact.mu_wall", mu_wall)?;
                finite_nonneg("contact.mu_r_wall", mu_r_wall)?;
                Ok(ContactLaw::HertzHistory(HertzHistory {
                    restitution,
                    beta: beta_from_restitution(restitution),
                    mu,
                    mu_wall,
                    mu_r,
                    mu_r_wall,
                    tangential_damping,
                    limit_force,
                }))
            }
            ContactSpec::Terms {
                ref normal,
                ref tangential,
                ref rolling,
            } => Ok(ContactLaw::Terms(TermsLaw {
                normal: normal.term()?,
                tangential: match tangential {
                    Some(t) => t.term()?,
                    None => TangentialChoice::None,
                },
                rolling: match rolling {
                    Some(r) => r.term()?,
                    None => RollingChoice::None,
                },
            })),
        }
    }

    /// Validates the scene and builds its world (settling `pour` sources).
    pub fn build(&self) -> Result<Built> {
        if self.version != VERSION {
            return Err(Error::input(
                "version",
                self.version,
                format!("this granudem reads scene version {VERSION}"),
            ));
        }
        // Materials.
        let mut names: Vec<&String> = self.materials.keys().collect();
        names.sort();
        if names.is_empty() {
            return Err(Error::input("materials", "{}", "at least one material is needed"));
        }
        let mut materials = Vec::new();
        for name in &names {
            let m = &self.materials[*name];
            let f = |k: &str| format!("materials.{name}.{k}");
            if !(m.youngs_modulus.is_finite() && m.youngs_modulus > 0.0) {
                return Err(Error::input(
                    f("youngs_modulus"),
                    m.youngs_modulus,
                    "Young's modulus must be a positive number of Pa",
                ));
            }
            if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
                return Err(Error::input(
                    f("poisson_ratio"),
                    m.poisson_ratio,
                    "Poisson's ratio must lie in (-1, 0.5)",
                ));
            }
            if !(m.density.is_finite() && m.density > 0.0) {
                return Err(Error::input(
                    f("density"),
                    m.density,
                    "density must be a positive number of kg/m^3",
                ));
            }
            materials.push(*m);
        }
        let material_index = |field: &str, name: &str| -> Result<u16> {
            names
                .iter()
                .position(|n| n.as_str() == name)
                .map(|k| k as u16)
                .ok_or_else(|| {
                    Error::input(
                        field,
                        name,
                        format!(
                            "no such material; known: {}",
                            names.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
                        ),
                    )
                })
        };
        let law = self.law()?;
        let gravity = Vec3::from(self.gravity);
        if !gravity.iter().all(|g| g.is_finite()) {
            return Err(Error::input("gravity", format!("{:?}", self.gravity), "must be finite"));
        }
        if self.particles.is_empty() {
            return Err(Error::input("particles", "[]", "at least one particle group is needed"));
        }
        let default_material = material_index("particles[0].material", &self.particles[0].material)?;
        let integrator = match self.time.integrator {
            IntegratorSpec::Verlet => Integrator::Verlet,
            IntegratorSpec::Pefrl => Integrator::Pefrl,
        };
        let mut world = World::new(materials, law, gravity, 1.0, integrator, 0.0);
        world.ledger_enabled = self.output.ledger;
        world.track_orientation = self.output.orientation;
        if !(self.limits.max_overlap_fraction > 0.0 && self.limits.max_overlap_fraction < 1.0) {
            return Err(Error::input(
                "limits.max_overlap_fraction",
                self.limits.max_overlap_fraction,
                "must lie in (0, 1)",
            ));
        }
        world.max_overlap_fraction = self.limits.max_overlap_fraction;

        // Container and walls.
        if let Some(c) = &self.container {
            if !(c.radius.is_finite() && c.radius > 0.0) {
                return Err(Error::input(
                    "container.radius",
                    c.radius,
                    "must be a positive length in m",
                ));
            }
            let mat = match &c.material {
                Some(m) => material_index("container.material", m)?,
                None => default_material,
            };
            let floor = world.walls.len();
            world.walls.push(wall(
                "floor",
                WallShape::Plane {
                    point: Vec3::new(c.axis[0], c.axis[1], c.floor_z),
                    normal: Vec3::z(),
                },
                mat,
                Vec3::zeros(),
            ));
            let side = world.walls.len();
            world.walls.push(wall(
                "side",
                WallShape::Cylinder {
                    axis_x: c.axis[0],
                    axis_y: c.axis[1],
                    radius: c.radius,
                },
                mat,
                Vec3::zeros(),
            ));
            let piston = match &c.piston {
                Some(p) => {
                    if !(p.z.is_finite() && p.z > c.floor_z) {
                        return Err(Error::input(
                            "container.piston.z",
                            p.z,
                            format!("the piston must start above the floor (z = {})", c.floor_z),
                        ));
                    }
                    finite("container.piston.velocity", p.velocity)?;
                    let k = world.walls.len();
                    world.walls.push(wall(
                        "piston",
                        WallShape::Plane {
                            point: Vec3::new(c.axis[0], c.axis[1], p.z),
                            normal: -Vec3::z(),
                        },
                        mat,
                        Vec3::new(0.0, 0.0, p.velocity),
                    ));
                    Some(k)
                }
                None => None,
            };
            world.container = Some(CylinderContainer {
                axis_x: c.axis[0],
                axis_y: c.axis[1],
                radius: c.radius,
                floor_z: c.floor_z,
                floor,
                side,
                piston,
            });
        }
        for (k, ws) in self.walls.iter().enumerate() {
            let field = |f: &str| format!("walls[{k}].{f}");
            match ws {
                WallSpec::Plane {
                    name,
                    point,
                    normal,
                    material,
                    velocity,
                } => {
                    let n = Vec3::from(*normal);
                    if !(n.norm() > 0.0 && n.iter().all(|x| x.is_finite())) {
                        return Err(Error::input(
                            field("normal"),
                            format!("{normal:?}"),
                            "must be a non-zero vector",
                        ));
                    }
                    let mat = match material {
                        Some(m) => material_index(&field("material"), m)?,
                        None => default_material,
                    };
                    world.walls.push(wall(
                        name,
                        WallShape::Plane {
                            point: Vec3::from(*point),
                            normal: n.normalize(),
                        },
                        mat,
                        Vec3::from(*velocity),
                    ));
                }
                WallSpec::Cylinder {
                    name,
                    axis,
                    radius,
                    material,
                } => {
                    if !(radius.is_finite() && *radius > 0.0) {
                        return Err(Error::input(field("radius"), radius, "must be a positive length in m"));
                    }
                    let mat = match material {
                        Some(m) => material_index(&field("material"), m)?,
                        None => default_material,
                    };
                    world.walls.push(wall(
                        name,
                        WallShape::Cylinder {
                            axis_x: axis[0],
                            axis_y: axis[1],
                            radius: *radius,
                        },
                        mat,
                        Vec3::zeros(),
                    ));
                }
            }
        }

        // Particles.
        let mut rng = SplitMix64::new(self.seed);
        let mut pours = Vec::new();
        for (g, group) in self.particles.iter().enumerate() {
            let field = format!("particles[{g}]");
            let mat = material_index(&format!("{field}.material"), &group.material)?;
            let density = world.materials[mat as usize].density;
            let first = world.particles.len();
            sources::insert(
                &mut world,
                &group.source,
                mat,
                density,
                &mut rng,
                &format!("{field}.source"),
            )?;
            if let sources::SourceSpec::Pour { rest, max_time, .. } = &group.source {
                pours.push((first, *rest, *max_time, format!("{field}.source")));
            }
        }
        if world.particles.is_empty() {
            return Err(Error::input(
                "particles",
                "(no particles)",
                "the sources produced no particle",
            ));
        }
        sources::check_inside_walls(&world)?;

        // Time step.
        let skin = match self.neighbour_skin {
            Some(s) if s.is_finite() && s > 0.0 => s,
            Some(s) => return Err(Error::input("neighbour_skin", s, "must be a positive length in m")),
            None => 0.4 * world.particles.radius.iter().cloned().fold(f64::INFINITY, f64::min),
        };
        world.neighbours = crate::neighbours::VerletList::new(skin);
        let expected = match self.time.expected_speed {
            Some(v) if v.is_finite() && v > 0.0 => v,
            Some(v) => {
                return Err(Error::input(
                    "time.expected_speed",
                    v,
                    "must be a positive speed in m/s",
                ))
            }
            None => timestep::expected_speed(&world),
        };
        let crit = timestep::critical_times(&world, expected);
        let dt = match (self.time.dt, self.time.dt_fraction) {
            (Some(_), Some(_)) => {
                return Err(Error::input(
                    "time.dt_fraction",
                    "(given with time.dt)",
                    "give either time.dt or time.dt_fraction, not both",
                ))
            }
            (Some(dt), None) => {
                if !(dt.is_finite() && dt > 0.0) {
                    return Err(Error::input("time.dt", dt, "must be a positive time in s"));
                }
                dt
            }
            (None, f) => {
                let f = f.unwrap_or(timestep::DEFAULT_FRACTION);
                if !(f.is_finite() && f > 0.0) {
                    return Err(Error::input("time.dt_fraction", f, "must be a positive fraction"));
                }
                f * crit.critical()
            }
        };
        if !self.time.force_dt {
            timestep::guard(
                dt,
                &crit,
                if self.time.dt.is_some() {
                    "time.dt"
                } else {
                    "time.dt_fraction"
                },
            )?;
        }
        world.dt = dt;
        if !(self.time.duration.is_finite() && self.time.duration >= 0.0) {
            return Err(Error::input(
                "time.duration",
                self.time.duration,
                "must be a non-negative time in s",
            ));
        }
        let steps = (self.time.duration / dt).round() as u64;
        if self.output.rows == 0 {
            return Err(Error::input("output.rows", 0, "at least one row"));
        }
        if let Some(v) = self.output.vtk.filter(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(Error::input("output.vtk", v, "must be a positive interval in s"));
        }
        if let Some(&k) = self.output.track.iter().find(|&&k| k >= world.particles.len()) {
            return Err(Error::input(
                "output.track",
                k,
                format!(
                    "the scene has {} particles (indices 0 to {})",
                    world.particles.len(),
                    world.particles.len().saturating_sub(1)
                ),
            ));
        }

        // Settle pours (§G4) before the run proper.
        let started = std::time::Instant::now();
        for (_, rest, max_time, field) in pours {
            sources::settle(&mut world, &rest, max_time, &field)?;
        }
        let pour_seconds = started.elapsed().as_secs_f64();
        let timing = Timing {
            dt,
            rayleigh_time: crit.rayleigh,
            contact_time: crit.contact,
            expected_speed: expected,
            dt_over_rayleigh: dt / crit.rayleigh,
            dt_over_contact_time: dt / crit.contact,
            steps,
        };
        Ok(Built {
            world,
            timing,
            stop_at_rest: self.time.stop_at_rest,
            output: self.output.clone(),
            pour_seconds,
        })
    }
}

fn wall(name: &str, shape: WallShape, material: u16, velocity: Vec3) -> Wall {
    Wall {
        name: name.to_string(),
        shape,
        material,
        velocity,
        force: Vec3::zeros(),
        normal_load: 0.0,
    }
}

pub(crate) fn finite(field: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::input(field, v, "must be a finite number"))
    }
}

pub(crate) fn finite_nonneg(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Error::input(field, v, "must be a finite number >= 0"))
    }
}

/// The JSON Schema of scene files.
pub fn schema() -> String {
    serde_json::to_string_pretty(&schemars::schema_for!(Scene)).expect("schema serialises")
}
