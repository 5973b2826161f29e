//! A sweep as a job array of a real Slurm: the test starts a private Slurm
//! on this machine (munged, slurmctld and slurmd from Debian's munge and
//! slurm-wlm, a generated slurm.conf with this machine as the one node and
//! its CPUs, state and logs in a temporary folder, its own ports), submits
//! the tiny fixture's `sweep.sbatch`, waits with `sbatch --wait`, collects,
//! and compares with the local run bit for bit. Then a task cancelled
//! mid-point (`scancel`) leaves no result, `--collect` names it, and its
//! rerun line completes the sweep. Then the inverse calibration with
//! `--slurm` (one job array a batch), stopped by `--stop-after` inside a
//! batch (the cut batch still a job array) and resumed, takes the local
//! search's path simulation for simulation. Every daemon started is stopped by pid,
//! also when the test fails. It needs root and the packages (`.ci/run`
//! installs them); where Slurm cannot start it fails, saying why.

mod common;

use common::read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The daemons of the private Slurm; dropping it stops them.
struct Slurm {
    dir: PathBuf,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

impl Drop for Slurm {
    fn drop(&mut self) {
        // Jobs first, so that no task outlives the test.
        if self.daemons.len() == 3 {
            let _ = Command::new(tool("scancel"))
                .args(["--user=root", "--full"])
                .env("SLURM_CONF", &self.conf)
                .status();
            std::thread::sleep(Duration::from_millis(500));
        }
        for (name, child) in self.daemons.iter_mut().rev() {
            let pid = child.id().to_string();
            let _ = Command::new("kill").args(["-TERM", &pid]).status();
            let t0 = Instant::now();
            while child.try_wait().ok().flatten().is_none() && t0.elapsed() < Duration::from_secs(10) {
                std::thread::sleep(Duration::from_millis(50));
            }
            if child.try_wait().ok().flatten().is_none() {
                let _ = child.kill();
                eprintln!("{name} (pid {pid}) did not stop on SIGTERM: killed");
            }
            let _ = child.wait();
        }
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        } else {
            eprintln!("the private Slurm's state and logs are kept in {}", self.dir.display());
        }
    }
}

fn tool(name: &str) -> PathBuf {
    for dir in ["/usr/sbin", "/usr/bin", "/sbin", "/bin"] {
        let p = Path::new(dir).join(name);
        if p.exists() {
            return p;
        }
    }
    panic!("`{name}` is not installed: apt-get install -y slurm-wlm munge (see .ci/run)");
}

/// A TCP port nobody listens on now, and the listener that holds it (kept
/// until the daemons are about to start, so that two calls differ).
fn free_port() -> (u16, std::net::TcpListener) {
    let l = std::net::TcpListener::bind("0.0.0.0:0").unwrap();
    (l.local_addr().unwrap().port(), l)
}

fn hostname() -> String {
    let out = Command::new("hostname").arg("-s").output().unwrap();
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

fn log_tail(p: &Path) -> String {
    let text = std::fs::read_to_string(p).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(15)..].join("\n")
}

impl Slurm {
    fn start() -> Slurm {
        let dir = std::env::temp_dir().join(format!("granudem-slurm-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for d in ["state", "spool", "munge"] {
            std::fs::create_dir_all(dir.join(d)).unwrap();
        }
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        std::fs::set_permissions(dir.join("munge"), std::fs::Permissions::from_mode(0o700)).unwrap();
        let mut slurm = Slurm {
            conf: dir.join("slurm.conf"),
            dir: dir.clone(),
            daemons: Vec::new(),
        };
        // munge: a fresh key, its own socket.
        let key = dir.join("munge/munge.key");
        let bytes: Vec<u8> = (0..1024u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8 ^ std::process::id() as u8)
            .collect();
        std::fs::write(&key, bytes).unwrap();
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o400)).unwrap();
        let socket = dir.join("munge/munge.socket");
        let munged = Command::new(tool("munged"))
            .arg("--foreground")
            .arg("--force")
            .arg(format!("--key-file={}", key.display()))
            .arg(format!("--socket={}", socket.display()))
            .arg(format!("--pid-file={}", dir.join("munge/munged.pid").display()))
            .arg(format!("--log-file={}", dir.join("munge/munged.log").display()))
            .arg(format!("--seed-file={}", dir.join("munge/munged.seed").display()))
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(dir.join("munged.stderr")).unwrap())
            .spawn()
            .expect("munged starts");
        slurm.daemons.push(("munged", munged));
        slurm.wait_for(|| socket.exists(), "munged's socket", &dir.join("munged.stderr"));
        let host = hostname();
        let cpus = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
        // The node's memory, MB (MemTotal in kB), so that --mem requests fit.
        let mem_mb = std::fs::read_to_string("/proc/meminfo")
            .ok()
            .and_then(|m| m.lines().next()?.split_whitespace().nth(1)?.parse::<u64>().ok())
            .map_or(2000, |kb| kb / 1024 * 9 / 10);
        let d = dir.display();
        let ((ctld, ctld_hold), (slurmd, slurmd_hold)) = (free_port(), free_port());
        let conf = format!(
            "ClusterName=granudemtest\n\
             SlurmctldHost={host}(127.0.0.1)\n\
             SlurmUser=root\n\
             SlurmdUser=root\n\
             SlurmctldPort={ctld}\n\
             SlurmdPort={slurmd}\n\
             AuthType=auth/munge\n\
             CredType=cred/munge\n\
             AuthInfo=socket={socket}\n\
             StateSaveLocation={d}/state\n\
             SlurmdSpoolDir={d}/spool\n\
             SlurmctldPidFile={d}/slurmctld.pid\n\
             SlurmdPidFile={d}/slurmd.pid\n\
             SlurmctldLogFile={d}/slurmctld.log\n\
             SlurmdLogFile={d}/slurmd.log\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             JobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\n\
             SchedulerType=sched/builtin\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_CPU\n\
             ReturnToService=2\n\
             MpiDefault=none\n\
             SwitchType=switch/none\n\
             NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={mem_mb} State=UNKNOWN\n\
             PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
            socket = socket.display(),
        );
        std::fs::write(&slurm.conf, conf).unwrap();
        // No cgroup is used (proctrack/linuxproc, task/none), but slurmd loads
        // a cgroup plugin anyway: v1 starts without systemd.
        std::fs::write(dir.join("cgroup.conf"), "CgroupPlugin=cgroup/v1\n").unwrap();
        drop((ctld_hold, slurmd_hold));
        for (name, args) in [("slurmctld", vec!["-D", "-i"]), ("slurmd", vec!["-D"])] {
            let child = Command::new(tool(name))
                .args(&args)
                .arg("-f")
                .arg(&slurm.conf)
                .env("SLURM_CONF", &slurm.conf)
                .stdout(Stdio::null())
                .stderr(std::fs::File::create(dir.join(format!("{name}.stderr"))).unwrap())
                .spawn()
                .unwrap_or_else(|e| panic!("{name} does not start: {e}"));
            slurm.daemons.push((name, child));
        }
        let conf = slurm.conf.clone();
        slurm.wait_for(
            || {
                let out = Command::new(tool("sinfo"))
                    .args(["-h", "-o", "%T"])
                    .env("SLURM_CONF", &conf)
                    .output();
                out.map(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
                    .unwrap_or(false)
            },
            "the node to be idle",
            &dir.join("slurmctld.log"),
        );
        slurm
    }

    /// Polls `ready` for up to 60 s; fails with the daemons' logs.
    fn wait_for(&mut self, mut ready: impl FnMut() -> bool, what: &str, log: &Path) {
        let t0 = Instant::now();
        while !ready() {
            for (name, child) in self.daemons.iter_mut() {
                if let Ok(Some(status)) = child.try_wait() {
                    panic!(
                        "{name} exited ({status}) while waiting for {what}:\n{}\n{}\n{}",
                        log_tail(&self.dir.join(format!("{name}.stderr"))),
                        log_tail(log),
                        log_tail(&self.dir.join("slurmd.log"))
                    );
                }
            }
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "Slurm did not come up (waiting for {what}):\n{}\n{}",
                log_tail(log),
                log_tail(&self.dir.join("slurmd.log"))
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    fn cmd(&self, name: &str) -> Command {
        let mut c = Command::new(tool(name));
        c.env("SLURM_CONF", &self.conf);
        c
    }

    /// Runs a Slurm client; returns its stdout, fails on error.
    fn run(&self, name: &str, args: &[&str]) -> String {
        let out = self.cmd(name).args(args).output().unwrap();
        if !out.status.success() {
            let mut tasks = String::new();
            for f in glob_logs(&self.dir.join("runs")) {
                tasks.push_str(&format!("--- {}\n{}\n", f.display(), log_tail(&f)));
            }
            panic!(
                "{name} {args:?} failed: {}\n{}\n{tasks}",
                String::from_utf8_lossy(&out.stderr),
                log_tail(&self.dir.join("slurmctld.log"))
            );
        }
        String::from_utf8_lossy(&out.stdout).into_owned()
    }
}

/// The array tasks' logs (`runs/*/slurm/*.out`).
fn glob_logs(runs: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for run in std::fs::read_dir(runs).into_iter().flatten().flatten() {
        for f in std::fs::read_dir(run.path().join("slurm"))
            .into_iter()
            .flatten()
            .flatten()
        {
            v.push(f.path());
        }
    }
    v.sort();
    v
}

#[test]
fn job_array_sweep_equals_the_local_run_and_survives_a_cancelled_task() {
    let slurm = Slurm::start();
    let fixture = common::tiny_fixture();
    let r = slurm.dir.join("runs");
    let (local, array, cancelled) = (r.join("local"), r.join("array"), r.join("cancelled"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    // Runs granudem; exit code and standard error.
    let granudem = |args: &[&str]| {
        let (c, _, e) = common::granudem(args);
        (c, e)
    };
    let plan = |dir: &Path| {
        let (c, e) = granudem(&[
            "--quiet",
            "calibrate",
            &fixture,
            "--plan",
            "--out",
            &s(dir),
            "--time-per-point",
            "10",
        ]);
        assert_eq!(c, 0, "{e}");
    };
    // --collect completes the sweep in `dir`: its calibration.csv is the local run's, bit for bit.
    let collected_equal_local = |dir: &Path, local: &Path| {
        let (c, e) = granudem(&["--quiet", "calibrate", "--collect", "--out", &s(dir)]);
        assert_eq!(c, 0, "{e}");
        assert!(
            read(&local.join("calibration.csv")) == read(&dir.join("calibration.csv")),
            "the collected calibration.csv of {} differs from the local run's",
            dir.display()
        );
    };

    let t0 = Instant::now();
    let (c, e) = granudem(&["--quiet", "calibrate", &fixture, "--out", &s(&local)]);
    assert_eq!(c, 0, "{e}");
    let local_s = t0.elapsed().as_secs_f64();

    // The whole sweep as one array, waited for by sbatch itself.
    plan(&array);
    let t0 = Instant::now();
    slurm.run("sbatch", &["--wait", "--quiet", &s(&array.join("sweep.sbatch"))]);
    let array_s = t0.elapsed().as_secs_f64();
    collected_equal_local(&array, &local);
    println!("local run {local_s:.1} s; job array (submit to last task) {array_s:.1} s");

    // Task 0 cancelled while it runs: no result of it, named by --collect.
    // The cancel is sent once squeue shows the task running; where squeue
    // saw it late and the point was already written before the cancel was
    // sent, the cancel missed the point (a race of the test, not a result
    // the cancel left): that try is repeated in a fresh folder, at most
    // three times. A result written after the cancel fails the test.
    let try_cancel = |dir: &Path| -> Option<(String, String)> {
        plan(dir);
        let job = slurm
            .run("sbatch", &["--parsable", &s(&dir.join("sweep.sbatch"))])
            .trim()
            .split(';')
            .next()
            .unwrap()
            .to_string();
        let task0 = format!("{job}_0");
        let t0 = Instant::now();
        loop {
            let state = slurm.run(
                "squeue",
                &["-h", &format!("--jobs={task0}"), "--states=all", "-o", "%T"],
            );
            if state.trim() == "RUNNING" {
                break;
            }
            assert!(
                !state.contains("COMPLETED") && t0.elapsed() < Duration::from_secs(60),
                "task 0 finished (or never ran) before it could be cancelled: {state}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        let sent = std::time::SystemTime::now();
        slurm.run("scancel", &[&task0]);
        let t0 = Instant::now();
        while !slurm.run("squeue", &["-h", &format!("--jobs={job}")]).trim().is_empty() {
            assert!(t0.elapsed() < Duration::from_secs(300), "the array did not finish");
            std::thread::sleep(Duration::from_millis(200));
        }
        let first = read(&dir.join("plan.csv"))
            .lines()
            .nth(1)
            .unwrap()
            .split(',')
            .nth(1)
            .unwrap()
            .to_string();
        let result0 = dir.join("points").join(format!("{first}.json"));
        let written = std::fs::metadata(&result0).and_then(|m| m.modified()).ok();
        if written.is_some_and(|w| w < sent) {
            println!(
                "task 0 of {} wrote its point before the cancel was sent: again",
                dir.display()
            );
            return None;
        }
        let log0 = glob_logs(&r)
            .into_iter()
            .find(|f| f.to_string_lossy().ends_with(&format!("{job}_0.out")));
        let log0 = log0.map(|f| read(&f)).unwrap_or_default();
        assert!(
            log0.contains("CANCELLED"),
            "task 0 was not cancelled mid-point (it may have finished first): its log says\n{log0}"
        );
        assert!(!result0.exists(), "the cancelled task left a result");
        Some((job, first))
    };
    let (cancelled, first) = (1..=3)
        .find_map(|k| {
            let dir = cancelled.with_file_name(format!("cancelled_{k}"));
            try_cancel(&dir).map(|(_, first)| (dir, first))
        })
        .expect("three tries, each cancelled after task 0 had written its point");
    let (c, e) = granudem(&["--quiet", "calibrate", "--collect", "--out", &s(&cancelled)]);
    assert_eq!(c, 1, "--collect of an incomplete sweep exits 1: {e}");
    assert!(e.contains(&first), "--collect names the cancelled point: {e}");
    let rerun = e
        .lines()
        .find_map(|l| l.trim().strip_prefix("sbatch "))
        .unwrap_or_else(|| panic!("no rerun line in: {e}"))
        .to_string();
    assert!(rerun.starts_with("--array=0 "), "the rerun is exactly task 0: {rerun}");
    let mut args: Vec<&str> = vec!["--wait", "--quiet"];
    args.extend(rerun.split_whitespace());
    slurm.run("sbatch", &args);
    collected_equal_local(&cancelled, &local);

    // The inverse calibration with each batch as a job array (`--slurm`)
    // takes the local search's path, simulation for simulation.
    let mut exp: serde_json::Value = serde_json::from_str(&read(Path::new(&fixture))).unwrap();
    exp["sweep"] = serde_json::json!({"design": "one_at_a_time", "parameters": {"mu_k": [0.2, 0.4]}, "seeds": [1]});
    exp["inverse"] = serde_json::json!({"simulations": 11, "initial": 5, "replicates": 3, "void_ratio": "global"});
    let inv_exp = r.join("inverse_experiment.json");
    std::fs::write(&inv_exp, exp.to_string()).unwrap();
    let target = r.join("dense.json");
    std::fs::write(&target, r#"{"e0": 0.3, "h_s_pa": 1e9, "n": 0.5}"#).unwrap();
    let (inv_local, inv_array) = (r.join("inverse_local"), r.join("inverse_array"));
    let search = |out: &Path| {
        [
            "-q",
            "calibrate",
            &s(&inv_exp),
            "--target",
            &s(&target),
            "--out",
            &s(out),
        ]
        .map(String::from)
    };
    let t0 = Instant::now();
    let local_args = search(&inv_local);
    let (c, e) = granudem(&local_args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(c, 0, "{e}");
    let inv_local_s = t0.elapsed().as_secs_f64();
    let on_slurm = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_granudem"))
            .env("SLURM_CONF", &slurm.conf)
            .env(
                "PATH",
                format!(
                    "{}:{}",
                    tool("sbatch").parent().unwrap().display(),
                    std::env::var("PATH").unwrap_or_default()
                ),
            )
            .args(search(&inv_array))
            .args(["--slurm", "--time-per-point", "10"])
            .args(extra)
            .output()
            .unwrap()
    };
    let t0 = Instant::now();
    // Stopped after 3 of the first batch's 5 simulations: those 3 run as a
    // job array too; --resume runs the rest.
    let out = on_slurm(&["--stop-after", "3"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let batch_dirs = || {
        std::fs::read_dir(inv_array.join("batches"))
            .map(|d| d.count())
            .unwrap_or(0)
    };
    assert_eq!(batch_dirs(), 1, "--stop-after's cut batch ran as one job array");
    let out = on_slurm(&["--resume"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let inv_array_s = t0.elapsed().as_secs_f64();
    assert_eq!(
        common::without_last_column(&inv_array.join("inverse.csv")),
        common::without_last_column(&inv_local.join("inverse.csv")),
        "the --slurm search's simulations differ from the local search's"
    );
    let batches = batch_dirs();
    assert!(batches >= 2, "one job array per batch: {batches} batch folders");
    println!("inverse: local {inv_local_s:.1} s; {batches} job arrays {inv_array_s:.1} s");
    drop(slurm);
}
