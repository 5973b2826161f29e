//! The driver's runs of steps ([`Stepper::steps`]) against the same number
//! of single steps, bit for bit, with and without the energy ledger.

use granudem::bench::throughput;
use granudem::particles::bits;
use granudem::step::Stepper;

/// `steps` in uneven runs, across the stability checks, gives the bits
/// of as many calls of `step`: positions, velocities, spins,
/// orientations, forces, the step count and the time; with the ledger
/// on (one step at a time) as well. From a bed whose layers have met.
#[test]
fn runs_of_steps_equal_steps_one_at_a_time() {
    let particles = throughput::positions(3, 3);
    for ledger in [false, true] {
        let mut one = throughput::world(&particles, 2140, ledger).unwrap();
        one.track_orientation = true;
        let mut s1 = Stepper::new();
        for _ in 0..2000 {
            s1.step(&mut one).unwrap();
        }
        assert!(s1.forces.counts.total() > particles.len(), "the layers have met");
        let mut runs = one.clone();
        let mut s2 = s1.clone();
        for _ in 0..140 {
            s1.step(&mut one).unwrap();
        }
        for count in [7, 43, 1, 0, 49, 40] {
            s2.steps(&mut runs, count).unwrap();
        }
        let (a, b) = (&one.particles, &runs.particles);
        assert!(s1.forces.has_torque, "the test's bed has friction torques");
        assert_eq!(bits(&a.position), bits(&b.position), "positions, ledger {ledger}");
        assert_eq!(bits(&a.velocity), bits(&b.velocity), "velocities, ledger {ledger}");
        assert_eq!(bits(&a.angular_velocity), bits(&b.angular_velocity), "spins");
        assert_eq!(bits(&a.force), bits(&b.force), "forces");
        let q = |p: &granudem::particles::Particles| -> Vec<[u64; 4]> {
            p.orientation
                .iter()
                .map(|q| q.coords.map(f64::to_bits).into())
                .collect()
        };
        assert_eq!(q(a), q(b), "orientations");
        assert_eq!((one.step, one.time.to_bits()), (runs.step, runs.time.to_bits()));
        assert_eq!(one.step, 2140);
    }
}
