//! Criterion benchmarks of the hot kernels of the settle-cylinder scene
//! (`reference/settle_cylinder`, N = 4893 from the peers' positions):
//! one contact's force law, the neighbour rebuild, the force stage and a
//! whole velocity-Verlet step. Throughput in elements/s = contacts/s or
//! particle-steps/s. `cargo bench --bench kernels`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use granudem::bench::throughput;
use granudem::contact::geometry::Geometry;
use granudem::contact::HertzHistory;
use granudem::material::Material;
use granudem::neighbours::VerletList;
use granudem::particles::Vec3;
use granudem::step::Stepper;
use granudem::world::World;

/// The settle world after `steps` steps (fused stage, no per-contact records).
fn settle(steps: u64) -> (World, Stepper) {
    let p = throughput::positions(1, 21);
    let mut w = throughput::world(&p, steps.max(1), false).unwrap();
    let mut st = Stepper::new();
    st.forces.path.records = false;
    st.prime(&mut w).unwrap();
    for _ in 0..steps {
        st.step(&mut w).unwrap();
    }
    (w, st)
}

fn contact_force(c: &mut Criterion) {
    let law = HertzHistory::new(0.5, 0.5, 0.0).terms();
    let material = Material {
        youngs_modulus: 5e6,
        poisson_ratio: 0.25,
        density: 2500.0,
    };
    let nu = material.poisson_ratio;
    let m = 4.0 / 3.0 * std::f64::consts::PI * 1e-9 * material.density;
    let geometry = |h: f64, vn: f64| Geometry {
        normal: Vec3::z(),
        overlap: h,
        radius: [1e-3, 1e-3],
        reduced_radius: 5e-4,
        reduced_mass: 0.5 * m,
        velocity: Vec3::new(1e-4, 2e-5, vn),
        angular_velocity: [Vec3::zeros(); 2],
        effective_modulus: material.youngs_modulus / (2.0 * (1.0 - nu * nu)),
        share: [0.5, 0.5],
        materials: [material; 2],
        wall: false,
    };
    let mut group = c.benchmark_group("contact_force");
    group.throughput(Throughput::Elements(1));
    group.bench_function("hertz_history normal + tangential (sticking)", |b| {
        b.iter(|| {
            let g = geometry(black_box(2e-6), black_box(-1e-3));
            let contact = law.normal_part(&g);
            let history = black_box([Vec3::new(1e-8, 0.0, 0.0), Vec3::zeros()]);
            let (spring, rolling) = law.tangential_part(&g, &contact, &history, 1e-5);
            black_box((
                contact.normal,
                contact.energy,
                spring.force,
                spring.history,
                rolling.torque,
            ))
        })
    });
    group.finish();
}

fn neighbour_rebuild(c: &mut Criterion) {
    let (w, _) = settle(2000);
    let n = w.particles.len();
    let mut group = c.benchmark_group("neighbour_rebuild");
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("cell list + Verlet list, N = 4893, skin 0.4 mm", |b| {
        let mut list = VerletList::new(4e-4);
        b.iter(|| black_box(list.rebuild(&w.particles.position, &w.particles.radius).len()))
    });
    group.finish();
}

fn force_stage_and_step(c: &mut Criterion) {
    let (w0, st0) = settle(3000);
    let n = w0.particles.len() as u64;
    let mut group = c.benchmark_group("settle_N4893_after_3000_steps");
    group.throughput(Throughput::Elements(n));
    for (name, fused) in [("force stage, fused", true), ("force stage, reference", false)] {
        group.bench_function(name, |b| {
            let (mut w, mut st) = (w0.clone(), st0.clone());
            st.forces.path.fast = fused;
            let dt = w.dt;
            b.iter(|| st.forces.evaluate(&mut w, dt).unwrap())
        });
    }
    group.bench_function("velocity-Verlet step (kick, drift, forces, kick)", |b| {
        let (mut w, mut st) = (w0.clone(), st0.clone());
        b.iter(|| st.step(&mut w).unwrap())
    });
    group.finish();
}

criterion_group!(benches, contact_force, neighbour_rebuild, force_stage_and_step);
criterion_main!(benches);
