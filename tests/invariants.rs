//! Physics invariants of the core: momentum conservation in a free
//! many-body collision, and bit-identical results for any thread count.

mod common;

use granudem::rng::SplitMix64;
use granudem::step::Stepper;
use serde_json::json;

/// A cloud of `n` grains with random velocities and spins, no walls, no
/// gravity, damped, frictional, rolling: every force comes in
/// action–reaction pairs.
fn cloud(n: usize, seed: u64) -> serde_json::Value {
    let mut rng = SplitMix64::new(seed);
    let side = 0.002 * (n as f64).cbrt() * 1.6;
    let mut particles = Vec::new();
    let mut placed: Vec<[f64; 3]> = Vec::new();
    while particles.len() < n {
        let x = [rng.range(0.0, side), rng.range(0.0, side), rng.range(0.0, side)];
        let r = rng.range(0.0008, 0.0012);
        if placed
            .iter()
            .any(|y| ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt() < 0.0025)
        {
            continue;
        }
        placed.push(x);
        // Implosion towards the centre plus noise: many collisions.
        let v: Vec<f64> = (0..3)
            .map(|k| -60.0 * (x[k] - 0.5 * side) + rng.range(-0.2, 0.2))
            .collect();
        let w: Vec<f64> = (0..3).map(|_| rng.range(-200.0, 200.0)).collect();
        particles.push(json!({"position": x, "radius": r, "velocity": v, "angular_velocity": w}));
    }
    json!({
        "version": 1,
        "materials": {"grain": {"youngs_modulus": 5e7, "poisson_ratio": 0.3, "density": 2500.0}},
        "contact": {"law": "oquendo_munoz_2008", "gamma_n": 2e6, "mu_k": 0.3, "mu_s": 0.4, "tan_theta_r": 0.05},
        "gravity": [0.0, 0.0, 0.0],
        "particles": [{"material": "grain", "source": {"kind": "explicit", "particles": particles}}],
        "time": {"dt_fraction": 0.1, "duration": 0.01},
        "output": {"ledger": false}
    })
}

#[test]
fn linear_momentum_is_conserved_in_a_free_collision() {
    let built = common::build(&cloud(300, 11));
    let mut world = built.world;
    let p0 = world.momentum();
    let scale: f64 = (0..world.particles.len())
        .map(|i| world.particles.mass[i] * world.particles.velocity[i].norm())
        .sum();
    let mut stepper = Stepper::new();
    stepper.prime(&mut world).unwrap();
    let mut collisions = 0;
    for _ in 0..3000 {
        stepper.step(&mut world).unwrap();
        collisions = collisions.max(stepper.forces.counts.total());
    }
    let drift = (world.momentum() - p0).norm() / scale;
    println!("momentum drift {drift:.3e} of Σ m|v| = {scale:.3e}; up to {collisions} contacts at once");
    assert!(collisions > 50, "the cloud must collide ({collisions} contacts)");
    assert!(
        drift < 1e-12,
        "linear momentum drifted by {drift:.3e} (relative) > 1e-12"
    );
}

/// Total angular momentum about the origin, Σ x × m v + I ω, and the sum of
/// the magnitudes of its terms (the scale its round-off is relative to).
fn angular_momentum(world: &granudem::world::World) -> (granudem::particles::Vec3, f64) {
    let p = &world.particles;
    let mut total = granudem::particles::Vec3::zeros();
    let mut scale = 0.0;
    for i in 0..p.len() {
        let orbital = p.position[i].cross(&(p.mass[i] * p.velocity[i]));
        let spin = p.inertia[i] * p.angular_velocity[i];
        total += orbital + spin;
        scale += orbital.norm() + spin.norm();
    }
    (total, scale)
}

/// The paper's law with rolling resistance and the twisting torque: each
/// sphere's lever arm reaches the one contact point (h shared by
/// compliance), so tangential forces, rolling moments and twisting torques
/// conserve the total angular momentum to round-off. With the lever R − h
/// on both spheres the contact points are h apart and every friction force
/// makes a torque h n × F^t: 4e-6 of the total here.
#[test]
fn angular_momentum_is_conserved_in_a_free_frictional_cluster() {
    let built = common::build(&cloud(300, 11));
    let mut world = built.world;
    let (l0, scale) = angular_momentum(&world);
    let mut stepper = Stepper::new();
    stepper.prime(&mut world).unwrap();
    let (mut collisions, mut holding) = (0, 0);
    for _ in 0..3000 {
        stepper.step(&mut world).unwrap();
        let c = &stepper.forces.counts;
        collisions = collisions.max(c.total());
        holding = holding.max(c.static_ + c.rolling);
    }
    let (l1, _) = angular_momentum(&world);
    let drift = (l1 - l0).norm() / scale;
    println!(
        "angular momentum drift {drift:.3e} of {scale:.3e}; up to {collisions} contacts, {holding} static or rolling"
    );
    assert!(
        collisions > 50 && holding > 10,
        "the cloud must collide and hold ({collisions}, {holding})"
    );
    assert!(
        drift < 1e-12,
        "angular momentum drifted by {drift:.3e} (relative) > 1e-12"
    );
}

#[test]
fn results_are_bit_identical_for_any_thread_count() {
    // Above the parallel threshold, so the reference stage's parallel
    // passes really run (the compact stage, `Path::fast`, is serial at
    // every thread count, and has the reference's bits).
    let scene = cloud(2500, 5);
    let run = |threads: usize, fast: bool| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let built = common::build(&scene);
            let mut world = built.world;
            let mut stepper = Stepper::new();
            stepper.forces.path.fast = fast;
            stepper.prime(&mut world).unwrap();
            for _ in 0..300 {
                stepper.step(&mut world).unwrap();
            }
            (
                world.particles.position.clone(),
                world.particles.angular_velocity.clone(),
            )
        })
    };
    let (x1, w1) = run(1, false);
    let (x2, w2) = run(2, false);
    let (x3, w3) = run(3, false);
    assert!(x1 == x2 && w1 == w2, "reference stage: 1 and 2 threads differ");
    assert!(x1 == x3 && w1 == w3, "reference stage: 1 and 3 threads differ");
    let (xc, wc) = run(2, true);
    assert!(
        x1 == xc && w1 == wc,
        "compact stage on 2 threads and reference stage differ"
    );
}
