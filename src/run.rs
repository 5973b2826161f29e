//! `granudem run SCENE.json`: run a scene and write `summary.json`,
//! `series.csv` and `particles.csv` (§C).

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::observe::{observe, Observation};
use crate::output_dir::{check_output_dir, prepare_output_dir, write_atomic};
use crate::scene::{Scene, Timing};
use crate::step::Stepper;
use crate::world::World;

/// What a run produced.
pub struct RunOutcome {
    pub world: World,
    pub stepper: Stepper,
    pub series: Vec<Observation>,
    pub summary: Summary,
    /// The tracked particles at every output row (`output.track`).
    pub track: Vec<crate::track::TrackRow>,
    /// The closed-form draw shot of the first tracked particle that starts
    /// on a plane, with its direction of motion and rolling axis.
    pub draw_shot: Option<(
        usize,
        crate::closed_form::billiard::DrawShot,
        crate::particles::Vec3,
        crate::particles::Vec3,
    )>,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub scene: String,
    pub particles: usize,
    pub integrator: String,
    pub timing: Timing,
    pub steps_taken: u64,
    pub simulated_time: f64,
    pub wall_seconds: f64,
    pub pour_seconds: f64,
    pub particle_steps_per_second: f64,
    pub threads: usize,
    pub stopped_at_rest: bool,
    pub neighbour_builds: u64,
    pub initial_energy: f64,
    pub energy_scale: f64,
    #[serde(rename = "final")]
    pub final_state: Observation,
}

/// Runs a scene to its end (or to rest), observing `output.rows` times;
/// with `output.vtk`, writes ParaView frames into `vtk_out` as it goes.
pub fn run_scene(scene: &Scene, progress: bool, vtk_out: Option<&Path>) -> Result<RunOutcome> {
    let built = scene.build()?;
    let mut world = built.world;
    let timing = built.timing;
    let mut stepper = Stepper::new();
    stepper.prime(&mut world)?;
    let steps = timing.steps;
    let every = (steps / built.output.rows).max(1);
    let samples = built.output.interior_samples;
    let mut series = vec![observe(&world, &stepper, 0)];
    let tracked = &built.output.track;
    let mut track = crate::track::rows(&world, &stepper, tracked);
    let draw_shot = tracked
        .iter()
        .find_map(|&id| crate::track::draw_shot(&world, id).map(|(s, a, b)| (id, s, a, b)));
    let vtk = built.output.vtk.zip(vtk_out);
    let mut frames = crate::vtk::Frames::default();
    let mut next_frame = world.time;
    let mut frame = |world: &World, stepper: &Stepper, frames: &mut crate::vtk::Frames, last: bool| -> Result<()> {
        if let Some((every, out)) = vtk {
            if world.time >= next_frame || last {
                frames.write(world, stepper, out)?;
                next_frame = world.time + every;
            }
        }
        Ok(())
    };
    frame(&world, &stepper, &mut frames, false)?;
    let bar = if progress && steps >= 20_000 {
        let b = indicatif::ProgressBar::new(steps);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} {msg} [{bar:40}] {pos}/{len} steps, {per_sec}, eta {eta}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        b.set_message(scene.name.clone());
        Some(b)
    } else {
        None
    };
    let started = Instant::now();
    let mut stopped_at_rest = false;
    let mut done = 0u64;
    while done < steps {
        let chunk = every.min(steps - done);
        stepper.steps_to_observation(&mut world, chunk)?;
        done += chunk;
        if let Some(b) = &bar {
            b.set_position(done);
        }
        let obs = observe(&world, &stepper, 0);
        let rest = built.stop_at_rest.is_some_and(|r| r.at_rest(&world, &obs));
        series.push(obs);
        track.extend(crate::track::rows(&world, &stepper, tracked));
        frame(&world, &stepper, &mut frames, rest || done >= steps)?;
        if rest {
            stopped_at_rest = true;
            break;
        }
    }
    let wall_seconds = started.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let Some((_, out)) = vtk {
        frames.collections(out)?;
    }
    let final_state = observe(&world, &stepper, samples);
    if let Some(last) = series.last_mut() {
        *last = final_state.clone();
    }
    let n = world.particles.len();
    let summary = Summary {
        scene: scene.name.clone(),
        particles: n,
        integrator: format!("{:?}", world.integrator).to_lowercase(),
        timing,
        steps_taken: done,
        simulated_time: world.time,
        wall_seconds,
        pour_seconds: built.pour_seconds,
        particle_steps_per_second: if wall_seconds > 0.0 {
            (n as f64 * done as f64) / wall_seconds
        } else {
            0.0
        },
        threads: rayon::current_num_threads(),
        stopped_at_rest,
        neighbour_builds: world.neighbours.builds,
        initial_energy: stepper.initial_energy,
        energy_scale: stepper.energy_scale,
        final_state,
    };
    Ok(RunOutcome {
        world,
        stepper,
        series,
        summary,
        track,
        draw_shot,
    })
}

fn fmt_opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.9e}")).unwrap_or_default()
}

/// The rows of `series.csv`.
pub fn series_csv(series: &[Observation]) -> String {
    let mut s = String::from(
        "time_s,step,kinetic_j,rotational_j,elastic_j,potential_j,damping_j,static_j,rolling_j,sliding_j,twist_j,wall_work_j,closure_j,closure_rel,\
         px,py,pz,static,rolling,sliding,wall_contacts,coordination,max_speed,unbalanced_force,bed_height_m,void_ratio,p_wall_pa,p_love_weber_pa,\
         static_slip_rms,static_roll_rms,twist_capped\n",
    );
    for o in series {
        let l = &o.ledger;
        s.push_str(&format!(
            "{:.9e},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.6e},{:.6e},{:.9e},{:.9e},{:.9e},{},{},{},{},{:.6},{:.6e},{:.6e},{:.9e},{},{},{},{:.3e},{:.3e},{}\n",
            o.time,
            o.step,
            o.kinetic,
            o.rotational,
            o.elastic,
            o.potential,
            l.normal_damping,
            l.static_friction,
            l.rolling,
            l.sliding,
            l.twist,
            l.wall_work,
            o.closure,
            o.closure_rel,
            o.momentum[0],
            o.momentum[1],
            o.momentum[2],
            o.contacts.static_,
            o.contacts.rolling,
            o.contacts.sliding,
            o.contacts.wall,
            o.coordination,
            o.max_speed,
            o.unbalanced_force,
            o.bed_height,
            fmt_opt(o.void_ratio),
            fmt_opt(o.wall_pressures.map(|w| w.mean_pa)),
            fmt_opt(o.love_weber_pa),
            o.static_slip_rms,
            o.static_roll_rms,
            o.twist_capped,
        ));
    }
    s
}

/// The rows of `particles.csv` (final state).
pub fn particles_csv(world: &World) -> String {
    let p = &world.particles;
    // Without `output.orientation` the orientations were not tracked.
    let q_columns = world.track_orientation;
    let mut s = String::from(if q_columns {
        "id,x,y,z,vx,vy,vz,wx,wy,wz,qw,qx,qy,qz,radius,mass,material\n"
    } else {
        "id,x,y,z,vx,vy,vz,wx,wy,wz,radius,mass,material\n"
    });
    for i in 0..p.len() {
        use std::fmt::Write;
        let (x, v, w, q) = (p.position[i], p.velocity[i], p.angular_velocity[i], p.orientation[i]);
        // Writing to a String cannot fail.
        let _ = write!(
            s,
            "{i},{:.12e},{:.12e},{:.12e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},",
            x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z
        );
        if q_columns {
            let _ = write!(s, "{:.12},{:.12},{:.12},{:.12},", q.w, q.i, q.j, q.k);
        }
        let _ = writeln!(s, "{:.9e},{:.9e},{}", p.radius[i], p.mass[i], p.material[i]);
    }
    s
}

/// The `run` command.
pub fn command(scene_path: &Path, out: &Path, quiet: bool) -> Result<Summary> {
    let scene = Scene::load(scene_path)?;
    check_output_dir(out)?;
    // ParaView frames are written while the scene runs.
    let vtk = scene.output.vtk.is_some();
    if vtk {
        prepare_output_dir(out, quiet)?;
    }
    let outcome = run_scene(&scene, !quiet, vtk.then_some(out))?;
    if !vtk {
        prepare_output_dir(out, quiet)?;
    }
    let summary = outcome.summary.clone();
    write_atomic(&out.join("series.csv"), series_csv(&outcome.series).as_bytes())?;
    write_atomic(&out.join("particles.csv"), particles_csv(&outcome.world).as_bytes())?;
    if !outcome.track.is_empty() {
        write_atomic(&out.join("track.csv"), crate::track::csv(&outcome.track).as_bytes())?;
    }
    if let Some((id, shot, along, axis)) = &outcome.draw_shot {
        crate::track::svg(&outcome.track, *id, shot, *along, *axis, &out.join("track.svg"))?;
    }
    let json = serde_json::to_string_pretty(&summary).map_err(|e| Error::Failed(e.to_string()))?;
    write_atomic(&out.join("summary.json"), json.as_bytes())?;
    if !quiet {
        print_summary(&summary, out);
    }
    Ok(summary)
}

fn print_summary(s: &Summary, out: &Path) {
    let f = &s.final_state;
    println!("scene            {}", s.scene);
    println!("particles        {}", s.particles);
    println!("integrator       {}", s.integrator);
    println!(
        "dt               {:.4e} s  ({:.4} T_R, {:.4} t_c)",
        s.timing.dt, s.timing.dt_over_rayleigh, s.timing.dt_over_contact_time
    );
    println!(
        "steps            {}  ({:.4e} s simulated{})",
        s.steps_taken,
        s.simulated_time,
        if s.stopped_at_rest { ", stopped at rest" } else { "" }
    );
    println!(
        "wall time        {:.3} s  ({:.3e} particle-steps/s, {} threads)",
        s.wall_seconds, s.particle_steps_per_second, s.threads
    );
    println!("energy closure   {:.3e} of {:.3e} J", f.closure_rel, s.energy_scale);
    println!(
        "contacts         static {}, rolling {}, sliding {} ({} with walls)",
        f.contacts.static_, f.contacts.rolling, f.contacts.sliding, f.contacts.wall
    );
    println!("coordination     {:.3}", f.coordination);
    if let Some(e) = f.void_ratio {
        println!(
            "void ratio       {:.4} (interior {})",
            e,
            f.void_ratio_interior.map(|x| format!("{x:.4}")).unwrap_or("-".into())
        );
    }
    if let (Some(w), Some(lw)) = (f.wall_pressures, f.love_weber_pa) {
        println!("pressure         walls {:.4e} Pa, Love-Weber {:.4e} Pa", w.mean_pa, lw);
    }
    println!("output           {}", out.display());
}
