//! The command line (§C). `main.rs` only calls [`main`].

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::error::{Error, Result};

#[derive(Parser, Debug)]
#[command(
    name = "granudem",
    version,
    about = "3D DEM of granular media (Oquendo & Muñoz 2008) with validation and calibration"
)]
pub struct Cli {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    /// Print nothing but errors.
    #[arg(long, short, global = true)]
    pub quiet: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scene: writes summary.json, series.csv, particles.csv.
    Run {
        /// Scene file (JSON; `granudem schema` prints its schema).
        scene: PathBuf,
        /// Output folder (default results/run).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run the validation catalogue: writes validation.csv; exit code 1 if a check fails.
    Validate {
        /// The quick subset (what CI runs).
        #[arg(long)]
        quick: bool,
        /// Output folder (default results/validate).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Benchmarks: accuracy against cost, throughput.
    Bench {
        /// A shorter run.
        #[arg(long)]
        quick: bool,
        /// Output folder (default results/bench).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Sweep the micro-parameters, compress a packing at each point, fit Bauer's law:
    /// calibration.csv, sensitivity.csv/.md, curves.csv, report.md, SVG plots; exit code 1
    /// if a point's simulation failed (named in report.md, the other points' tables written).
    Calibrate {
        /// Experiment file (`"experiment": "calibration"`); default: the embedded one.
        experiment: Option<PathBuf>,
        /// Output folder (default results/calibrate).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue an interrupted sweep in --out (finished points are kept).
        #[arg(long)]
        resume: bool,
        /// Stop after this many new points (the rest with --resume).
        #[arg(long)]
        stop_after: Option<usize>,
        /// Inverse calibration: the grain parameters (within the box of
        /// sweep.parameters) that reproduce this compression curve — a CSV
        /// with columns p_pa,e[,e_sd] or a JSON {"e0","h_s_pa","n"}; writes
        /// inverse.json, inverse.csv, inverse.svg, report.md.
        #[arg(long, value_name = "TARGET", conflicts_with_all = ["plan", "point", "collect"])]
        target: Option<PathBuf>,
        /// --target: run each batch of simulations as a Slurm job array
        /// (sbatch --wait) in --out, which every node must see; the
        /// resource flags below apply to each task.
        #[arg(long, requires = "target")]
        slurm: bool,
        /// Plan the sweep for a Slurm cluster: write the point list and
        /// sweep.sbatch (one array task per point) into --out, run nothing.
        #[arg(long, conflicts_with_all = ["point", "collect", "resume", "stop_after"])]
        plan: bool,
        /// Run point K of the sweep planned in --out (what each array task
        /// runs; K is $SLURM_ARRAY_TASK_ID).
        #[arg(long, value_name = "K", conflicts_with_all = ["collect", "resume", "stop_after", "experiment"])]
        point: Option<usize>,
        /// Build the outputs from the finished points in --out; name the
        /// missing ones and print the sbatch line that reruns them (exit 1).
        #[arg(long, conflicts_with_all = ["resume", "stop_after", "experiment"])]
        collect: bool,
        /// --plan, --slurm: at most this many tasks at once (sbatch --array=…%K).
        #[arg(long)]
        array_limit: Option<usize>,
        /// --plan, --slurm: time limit of one task, minutes (default: twice the
        /// slowest point already finished in --out, else 120).
        #[arg(long)]
        time_per_point: Option<f64>,
        /// --plan, --slurm: CPUs of one task.
        #[arg(long, default_value_t = 1)]
        cpus_per_task: usize,
        /// --plan, --slurm: memory of one task, MB.
        #[arg(long, default_value_t = 1000)]
        mem_mb: u64,
    },
    /// Fit Bauer's law to a curve (CSV with columns p_pa,e): writes fit.json.
    Fit {
        /// The curve.
        curve: PathBuf,
        /// Output folder (default results/fit).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print the JSON Schema of scene files.
    Schema,
}

/// Parses the arguments and runs the command; returns the exit code.
pub fn main() -> Result<i32> {
    let cli = Cli::parse();
    if let Some(t) = cli.threads {
        if t == 0 {
            return Err(Error::input("--threads", 0, "at least one thread"));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .map_err(|e| Error::Failed(e.to_string()))?;
    }
    match cli.command {
        Command::Run { scene, out } => {
            let out = out.unwrap_or_else(|| PathBuf::from("results/run"));
            crate::run::command(&scene, &out, cli.quiet)?;
        }
        Command::Validate { quick, out } => {
            let out = out.unwrap_or_else(|| PathBuf::from("results/validate"));
            let all_pass = crate::validate::command(quick, &out, cli.quiet)?;
            return Ok(if all_pass { 0 } else { 1 });
        }
        Command::Bench { quick, out } => {
            let out = out.unwrap_or_else(|| PathBuf::from("results/bench"));
            crate::bench::command(quick, &out, cli.quiet)?;
        }
        Command::Calibrate {
            experiment,
            out,
            resume,
            stop_after,
            plan,
            point,
            collect,
            array_limit,
            time_per_point,
            cpus_per_task,
            mem_mb,
            target,
            slurm,
        } => {
            let out = out.unwrap_or_else(|| PathBuf::from("results/calibrate"));
            use crate::calibrate::cluster;
            let opts = cluster::PlanOptions {
                limit: array_limit,
                minutes: time_per_point,
                cpus: cpus_per_task,
                mem_mb,
            };
            let resources_given =
                array_limit.is_some() || time_per_point.is_some() || cpus_per_task != 1 || mem_mb != 1000;
            if resources_given && !plan && !slurm {
                return Err(Error::input(
                    "--array-limit/--time-per-point/--cpus-per-task/--mem-mb",
                    "(given)",
                    "these set a job array's resources: use them with --plan, or with --target and --slurm",
                ));
            }
            if let Some(t) = target {
                crate::calibrate::inverse::command(
                    experiment.as_deref(),
                    &t,
                    &out,
                    resume,
                    cli.quiet,
                    stop_after,
                    slurm.then_some(opts),
                )?;
            } else if plan {
                let (exp, text) = crate::calibrate::load_experiment(experiment.as_deref())?;
                cluster::plan(&exp, &text, &out, &opts, cli.quiet)?;
            } else if let Some(k) = point {
                cluster::point(&out, k, cli.quiet)?;
            } else if collect {
                return Ok(if cluster::collect(&out, cli.quiet)? { 0 } else { 1 });
            } else {
                crate::calibrate::command(experiment.as_deref(), &out, resume, cli.quiet, stop_after)?;
            }
        }
        Command::Fit { curve, out } => {
            let out = out.unwrap_or_else(|| PathBuf::from("results/fit"));
            let report = crate::fit::fit_curve_file(&curve, &out, cli.quiet)?;
            if !cli.quiet {
                println!("{report}");
            }
        }
        Command::Schema => println!("{}", crate::scene::schema()),
    }
    Ok(0)
}
