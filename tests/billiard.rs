//! §E1: the billiard draw shot against its closed form (the paper's Fig. 1).

mod common;

use granudem::closed_form::billiard::DrawShot;
use granudem::contact::ContactState;
use granudem::step::Stepper;

struct Measured {
    t1: f64,
    v1: f64,
    omega1: f64,
    t_rest: f64,
    /// Largest horizontal speed from two steps after the time of rest on.
    creep: f64,
    /// Largest |v − v_theory| over the whole run, m/s.
    max_dev_v: f64,
}

fn run(v0: f64, omega0: f64) -> (Measured, DrawShot) {
    let mut scene = common::example("billiard");
    let p = &mut scene["particles"][0]["source"]["particles"][0];
    p["velocity"] = serde_json::json!([v0, 0.0, 0.0]);
    p["angular_velocity"] = serde_json::json!([0.0, omega0, 0.0]);
    let built = common::build(&scene);
    let mut world = built.world;
    let (m, i, r) = (
        world.particles.mass[0],
        world.particles.inertia[0],
        world.particles.radius[0],
    );
    let h = r - world.particles.position[0].z;
    let c = scene["contact"].clone();
    let theory = DrawShot {
        v0,
        omega0,
        lever: r - h,
        mass: m,
        inertia: i,
        mu_k: c["mu_k"].as_f64().unwrap(),
        tan_theta_r: c["tan_theta_r"].as_f64().unwrap(),
        g: 9.81,
    };
    let mut stepper = Stepper::new();
    stepper.prime(&mut world).unwrap();
    let mut t1 = None;
    let mut v1 = 0.0;
    let mut omega1 = 0.0;
    // The slide end located within its step, as the validation does.
    let mut slide = granudem::validate::billiard::SlideEnd::default();
    let mut t_rest = None;
    let mut rest_step = 0;
    let mut creep: f64 = 0.0;
    let mut max_dev_v: f64 = 0.0;
    let end = 1.3 * theory.t_rest();
    while world.time < end {
        stepper.step(&mut world).unwrap();
        let state = world.wall_state[0];
        let v = world.particles.velocity[0];
        let wy = world.particles.angular_velocity[0].y;
        if t1.is_none() && state == ContactState::Sliding {
            slide.sliding(world.time, v.x, wy);
        } else if t1.is_none() {
            let (t, v_end, w_end) = slide.locate(theory.lever, world.time, v.x, wy);
            t1 = Some(t);
            v1 = v_end;
            omega1 = w_end;
        }
        if t1.is_some() && t_rest.is_none() && state == ContactState::Static {
            t_rest = Some(world.time);
            rest_step = world.step;
        }
        if t_rest.is_some() && world.step >= rest_step + 2 {
            creep = creep.max((v.x * v.x + v.y * v.y).sqrt());
        }
        max_dev_v = max_dev_v.max((v.x - theory.state(world.time).0).abs());
    }
    (
        Measured {
            t1: t1.expect("never stopped sliding"),
            v1,
            omega1,
            t_rest: t_rest.expect("never came to rest"),
            creep,
            max_dev_v,
        },
        theory,
    )
}

fn check(v0: f64, omega0: f64) {
    let (m, th) = run(v0, omega0);
    let e_t1 = common::rel(m.t1, th.t1());
    let e_v1 = common::rel(m.v1, th.v1());
    let e_w1 = common::rel(m.omega1, th.omega1());
    let e_rest = common::rel(m.t_rest, th.t_rest());
    println!(
        "v0 {v0} ω0 {omega0}: t1 {:.6} vs {:.6} ({e_t1:.2e}); v1 {:.6} vs {:.6} ({e_v1:.2e}); ω1 {:.4} vs {:.4} ({e_w1:.2e}); t_rest {:.5} vs {:.5} ({e_rest:.2e}); creep {:.2e} m/s; max |Δv| {:.2e} m/s",
        m.t1, th.t1(), m.v1, th.v1(), m.omega1, th.omega1(), m.t_rest, th.t_rest(), m.creep, m.max_dev_v
    );
    assert!(
        e_t1 < 1e-3,
        "t1: measured {} expected {} (rel {e_t1:.2e} > 1e-3)",
        m.t1,
        th.t1()
    );
    assert!(
        e_v1 < 1e-3,
        "v1: measured {} expected {} (rel {e_v1:.2e} > 1e-3)",
        m.v1,
        th.v1()
    );
    assert!(
        e_rest < 5e-3,
        "time of rest: measured {} expected {} (rel {e_rest:.2e} > 5e-3)",
        m.t_rest,
        th.t_rest()
    );
    assert!(
        m.creep < 1e-9,
        "creeping after rest: horizontal speed {:.3e} m/s > 1e-9",
        m.creep
    );
}

/// Backspin strong enough that the ball comes back (R|ω0| > 2.5 v0).
#[test]
fn retro_draw_shot_comes_back_and_stops() {
    let (_, th) = run(1.0, -400.0);
    assert!(th.v1() < 0.0, "the chosen case must come back");
    check(1.0, -400.0);
}

/// Forward (top) spin faster than rolling: friction accelerates the ball.
#[test]
fn forward_spin_accelerates_then_rolls_to_rest() {
    check(0.5, 150.0);
}

/// The R' = R − h lever matters at this stiffness: with R instead of R' the
/// closed-form time of rest moves by more than its tolerance, so the checks
/// above can tell the two apart.
#[test]
fn the_modified_radius_is_resolved() {
    let (_, th) = run(1.0, -400.0);
    let radius = (th.inertia / (0.4 * th.mass)).sqrt();
    let rigid = DrawShot { lever: radius, ..th };
    let (dt1, dv1, drest) = (
        common::rel(rigid.t1(), th.t1()),
        common::rel(rigid.v1(), th.v1()),
        common::rel(rigid.t_rest(), th.t_rest()),
    );
    println!("R vs R': t1 {dt1:.2e}, v1 {dv1:.2e}, t_rest {drest:.2e}");
    assert!(
        dv1 > 1e-3 || dt1 > 1e-3 || drest > 5e-3,
        "R and R' agree within the tolerances: t1 {dt1:.2e}, v1 {dv1:.2e}, t_rest {drest:.2e}"
    );
}
