//! Invariants of the model and the integrator: energy ledger closure (and
//! its dt² convergence), linear momentum, Newton's third law per contact,
//! |friction| ≤ μ|F^n| per contact, no negative dissipation, mirror and
//! permutation symmetry of a two-grain collision, and bit-identical results
//! for 1 and 2 threads above the parallel threshold (2048 particles).
//!
//! Tolerances (docs/validation.md): round-off bounds where the property is
//! exact by construction (1e-12 relative for momentum, third law, symmetry;
//! 1e-12 over the bound for friction and dissipation; exactly 0 for
//! determinism); the ledger's closure is the integrator's error and must
//! shrink by 4 per halving of dt (tolerance 15% on the ratio: the error is
//! not yet in its asymptotic regime at coarse dt) and stay below 1e-3 of
//! the energy scale at the default dt.

use serde_json::{json, Value};

use super::scenes::{self, Mat};
use super::Row;
use crate::rng::SplitMix64;
use crate::step::Stepper;
use crate::world::World;

const CLOUD_MAT: Mat = Mat {
    e: 5e7,
    nu: 0.3,
    rho: 2500.0,
};

/// `n` grains at random non-overlapping positions in a cube, imploding with
/// random spins; damped, frictional, rolling. With `floor`, they fall under
/// gravity onto the plane z = 0 instead.
pub fn cloud(n: usize, seed: u64, floor: bool) -> Value {
    let mut rng = SplitMix64::new(seed);
    let side = 0.002 * (n as f64).cbrt() * 1.6;
    let cell = 0.0025;
    let mut grid: std::collections::HashMap<(i64, i64, i64), Vec<[f64; 3]>> = Default::default();
    let mut particles = Vec::new();
    while particles.len() < n {
        let x = [rng.range(0.0, side), rng.range(0.0, side), rng.range(0.0012, side)];
        let r = rng.range(0.0008, 0.0012);
        let c = |v: f64| (v / cell).floor() as i64;
        let (cx, cy, cz) = (c(x[0]), c(x[1]), c(x[2]));
        let mut close = false;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(v) = grid.get(&(cx + dx, cy + dy, cz + dz)) {
                        close |= v.iter().any(|y| {
                            ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt() < cell
                        });
                    }
                }
            }
        }
        if close {
            continue;
        }
        grid.entry((cx, cy, cz)).or_default().push(x);
        let v: Vec<f64> = if floor {
            (0..3).map(|_| rng.range(-0.3, 0.3)).collect()
        } else {
            (0..3)
                .map(|k| -60.0 * (x[k] - 0.5 * side) + rng.range(-0.2, 0.2))
                .collect()
        };
        let w: Vec<f64> = (0..3).map(|_| rng.range(-200.0, 200.0)).collect();
        particles.push(json!({"position": x, "radius": r, "velocity": v, "angular_velocity": w}));
    }
    let contact = json!({"gamma_n": 2e6, "mu_k": 0.3, "mu_s": 0.4, "tan_theta_r": 0.05});
    let gravity = if floor { [0.0, 0.0, -scenes::G] } else { [0.0; 3] };
    let mut v = scenes::scene(
        CLOUD_MAT,
        if floor { Some(None) } else { None },
        particles,
        contact,
        gravity,
    );
    v["time"]["dt_fraction"] = json!(0.1);
    v
}

fn steps(world: &mut World, st: &mut Stepper, n: usize, mut each: impl FnMut(&World, &Stepper)) -> crate::Result<()> {
    for _ in 0..n {
        st.step(world)?;
        each(world, st);
    }
    Ok(())
}

/// |Ledger closure| / energy scale after `duration` s of a cloud of `n`
/// grains at dt fraction `f`.
fn closure_at(n: usize, floor: bool, friction: bool, f: f64, duration: f64) -> crate::Result<f64> {
    let mut v = cloud(n, 3, floor);
    if !friction {
        v["contact"] = json!({"law": "oquendo_munoz_2008", "gamma_n": 2e6});
    }
    v["time"]["dt_fraction"] = json!(f);
    let (built, mut st) = scenes::start(&v)?;
    let mut world = built.world;
    while world.time < duration {
        st.step(&mut world)?;
    }
    Ok(st.closure(&world).abs() / st.energy_scale)
}

/// A two-grain oblique collision with spins, damped and frictional.
fn two_grains(mirror: bool, swap: bool) -> Value {
    let s = if mirror { -1.0 } else { 1.0 };
    let r = 0.001;
    // Mirror x → −x: positions and velocities flip x; ω (a pseudovector)
    // flips y and z.
    let a = scenes::particle([0.0, 0.0, 0.0], r, [s * 0.5, 0.1, 0.05], [30.0, s * -80.0, s * 20.0]);
    let b = scenes::particle(
        [s * 0.0023, 0.0004, 0.0002],
        1.2 * r,
        [s * -0.3, 0.0, 0.0],
        [-10.0, s * 5.0, s * 60.0],
    );
    let particles = if swap { vec![b, a] } else { vec![a, b] };
    let contact = json!({"gamma_n": 2e6, "mu_k": 0.3, "mu_s": 0.4, "tan_theta_r": 0.05});
    scenes::scene(CLOUD_MAT, None, particles, contact, [0.0; 3])
}

type State = Vec<[f64; 9]>;

fn run_two(mirror: bool, swap: bool, n: usize) -> crate::Result<(State, f64)> {
    let (built, mut st) = scenes::start(&two_grains(mirror, swap))?;
    let mut world = built.world;
    let mut third: f64 = 0.0;
    steps(&mut world, &mut st, n, |w, _| {
        let p = &w.particles;
        let scale = p.force[0].norm().max(p.force[1].norm());
        if scale > 0.0 {
            third = third.max((p.force[0] + p.force[1]).norm() / scale);
        }
    })?;
    let p = &world.particles;
    let state = (0..2)
        .map(|i| {
            let (x, v, w) = (p.position[i], p.velocity[i], p.angular_velocity[i]);
            [x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z]
        })
        .collect();
    Ok((state, third))
}

/// Rows of the invariants family.
pub fn rows(quick: bool) -> Vec<Row> {
    let mut rows = Vec::new();

    // Energy ledger: closure at dt fraction 0.1, and its convergence, in
    // three regimes: a free frictional cloud, grains on a frictionless
    // floor under gravity, and (full run) frictional grains on a floor
    // under gravity.
    let mut ledger_cases: Vec<(&str, usize, bool, bool)> = vec![
        ("invariant/ledger,free_frictional_cloud,120_grains", 120, false, true),
        (
            "invariant/ledger,frictionless_grains_on_floor,120_grains",
            120,
            true,
            false,
        ),
    ];
    if !quick {
        ledger_cases.push((
            "invariant/ledger,frictional_grains_on_floor,120_grains",
            120,
            true,
            true,
        ));
    }
    for (label, n, floor, friction) in ledger_cases {
        let c = |f| closure_at(n, floor, friction, f, 0.02);
        match (c(0.1), c(0.05), c(0.025)) {
            (Ok(c1), Ok(c2), Ok(c3)) => {
                rows.push(Row::scaled(label, "|closure|/energy_scale,dt=0.1", c1, 0.0, 1.0, 1e-3));
                rows.push(Row::rel(
                    label,
                    "closure_ratio_dt_halved(0.1->0.05)",
                    c1 / c2,
                    4.0,
                    0.15,
                ));
                rows.push(Row::rel(
                    label,
                    "closure_ratio_dt_halved(0.05->0.025)",
                    c2 / c3,
                    4.0,
                    0.15,
                ));
            }
            (Err(e), _, _) | (_, Err(e), _) | (_, _, Err(e)) => rows.push(Row::error(label, &e)),
        }
    }

    // Free cloud: momentum, friction bound per contact.
    let label = "invariant/free_cloud,300_grains";
    let res = (|| {
        let (built, mut st) = scenes::start(&cloud(300, 11, false))?;
        let mut world = built.world;
        let p0 = world.momentum();
        let scale: f64 = (0..world.particles.len())
            .map(|i| world.particles.mass[i] * world.particles.velocity[i].norm())
            .sum();
        let mu_s = 0.4;
        let mut friction: f64 = 0.0;
        let mut contacts = 0;
        steps(&mut world, &mut st, 3000, |_, st| {
            for c in st.forces.pair.iter().filter(|c| c.touching()) {
                let fnorm = (c.elastic + c.damping).abs();
                let ft = c.tangential.norm();
                if ft > 0.0 {
                    friction = friction.max(ft / (mu_s * fnorm));
                }
            }
            contacts = contacts.max(st.forces.counts.total());
        })?;
        let drift = (world.momentum() - p0).norm() / scale;
        Ok(vec![
            Row::scaled(label, "momentum_drift/sum(m|v|)", drift, 0.0, 1.0, 1e-12),
            Row::new(
                label,
                "max|F_t|/(mu_s|F_n|)",
                friction,
                1.0,
                (friction - 1.0).max(0.0),
                1e-12,
            ),
            Row::new(
                label,
                "max_contacts_at_once(>50)",
                contacts as f64,
                50.0,
                if contacts > 50 { 0.0 } else { 1.0 },
                0.0,
            ),
        ])
    })();
    match res {
        Ok(mut r) => rows.append(&mut r),
        Err(e) => rows.push(Row::error(label, &e)),
    }

    // Grains on a floor: dissipation per mechanism never negative, friction
    // bound on wall contacts.
    let label = "invariant/floor_cloud,120_grains";
    let res = (|| {
        let (built, mut st) = scenes::start(&cloud(120, 3, true))?;
        let mut world = built.world;
        let scale = st.energy_scale;
        let mut prev = world.ledger;
        let mut worst = [0.0f64; 4];
        let mut cumulative = [0.0f64; 4];
        let mut friction: f64 = 0.0;
        let mut wall_contacts = 0usize;
        steps(&mut world, &mut st, if quick { 3000 } else { 8000 }, |w, st| {
            let l = w.ledger;
            let d = [
                l.normal_damping - prev.normal_damping,
                l.rolling - prev.rolling,
                l.sliding - prev.sliding,
                l.twist - prev.twist,
            ];
            let c = [l.normal_damping, l.rolling, l.sliding, l.twist];
            for k in 0..4 {
                worst[k] = worst[k].min(d[k] / scale);
                cumulative[k] = cumulative[k].min(c[k] / scale);
            }
            prev = l;
            for c in st.forces.wall.iter().chain(&st.forces.pair).filter(|c| c.touching()) {
                let ft = c.tangential.norm();
                if ft > 0.0 {
                    friction = friction.max(ft / (0.4 * (c.elastic + c.damping).abs()));
                }
            }
            wall_contacts = wall_contacts.max(st.forces.counts.wall);
        })?;
        let mut rs = Vec::new();
        for (k, name) in ["normal_damping", "rolling", "sliding", "twist"].iter().enumerate() {
            rs.push(Row::new(
                label,
                format!("min_cumulative_dissipation/energy_scale,{name}"),
                cumulative[k],
                0.0,
                (-cumulative[k]).max(0.0),
                1e-12,
            ));
            if quick {
                continue;
            }
            rs.push(Row::new(
                label,
                format!("min_step_dissipation/energy_scale,{name}"),
                worst[k],
                0.0,
                (-worst[k]).max(0.0),
                1e-12,
            ));
        }
        rs.push(Row::new(
            label,
            "max|F_t|/(mu_s|F_n|),walls_and_pairs",
            friction,
            1.0,
            (friction - 1.0).max(0.0),
            1e-12,
        ));
        rs.push(Row::new(
            label,
            "wall_contacts(>0)",
            wall_contacts as f64,
            1.0,
            if wall_contacts > 0 { 0.0 } else { 1.0 },
            0.0,
        ));
        Ok(rs)
    })();
    match res {
        Ok(mut r) => rows.append(&mut r),
        Err(e) => rows.push(Row::error(label, &e)),
    }

    // Two grains: third law per contact, mirror and permutation symmetry.
    let label = "invariant/two_grains";
    let n = 3000;
    match (
        run_two(false, false, n),
        run_two(true, false, n),
        run_two(false, true, n),
    ) {
        (Ok((a, third)), Ok((m, _)), Ok((s, _))) => {
            rows.push(Row::scaled(label, "max|F_i+F_j|/|F|", third, 0.0, 1.0, 1e-12));
            // Mirror: x, v_x, ω_y, ω_z flip.
            let flip = [-1.0, 1.0, 1.0, -1.0, 1.0, 1.0, 1.0, -1.0, -1.0];
            let scale = |k: usize| {
                if k < 3 {
                    0.001
                } else if k < 6 {
                    0.5
                } else {
                    100.0
                }
            };
            let mut mirror: f64 = 0.0;
            let mut perm: f64 = 0.0;
            for i in 0..2 {
                for k in 0..9 {
                    mirror = mirror.max((m[i][k] - flip[k] * a[i][k]).abs() / scale(k));
                    perm = perm.max((s[1 - i][k] - a[i][k]).abs() / scale(k));
                }
            }
            // The collision must have happened: grain 0's velocity changed.
            let moved = (a[0][3] - 0.5).abs() / 0.5;
            rows.push(Row::new(
                label,
                "collided:|dv_x|/v0(>0.01)",
                moved,
                0.01,
                if moved > 0.01 { 0.0 } else { 1.0 },
                0.0,
            ));
            rows.push(Row::scaled(
                label,
                "mirror_x:max_state_difference",
                mirror,
                0.0,
                1.0,
                1e-12,
            ));
            rows.push(Row::scaled(
                label,
                "permutation:max_state_difference",
                perm,
                0.0,
                1.0,
                1e-12,
            ));
        }
        (Err(e), _, _) | (_, Err(e), _) | (_, _, Err(e)) => rows.push(Row::error(label, &e)),
    }

    // Determinism: 1 and 2 threads, above the parallel threshold.
    let label = "invariant/threads,2500_grains";
    let scene = cloud(2500, 5, false);
    let run = |threads: usize| -> crate::Result<(Vec<crate::particles::Vec3>, Vec<crate::particles::Vec3>)> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| crate::Error::Failed(e.to_string()))?;
        pool.install(|| {
            let (built, mut st) = scenes::start(&scene)?;
            let mut world = built.world;
            steps(&mut world, &mut st, if quick { 100 } else { 300 }, |_, _| {})?;
            Ok((
                world.particles.position.clone(),
                world.particles.angular_velocity.clone(),
            ))
        })
    };
    match (run(1), run(2)) {
        (Ok((x1, w1)), Ok((x2, w2))) => {
            let differ =
                x1.iter().zip(&x2).filter(|(a, b)| a != b).count() + w1.iter().zip(&w2).filter(|(a, b)| a != b).count();
            rows.push(Row::scaled(
                label,
                "values_not_bit_identical_1_vs_2_threads",
                differ as f64,
                0.0,
                1.0,
                0.0,
            ));
        }
        (Err(e), _) | (_, Err(e)) => rows.push(Row::error(label, &e)),
    }
    rows
}
