//! `refspread slurm`: the scripts it writes (run by hand with bash, no Slurm needed), its errors,
//! and the real thing: a one-node Slurm cluster brought up here (munged, slurmctld and slurmd
//! with a generated slurm.conf in a temporary folder, all on 127.0.0.1), `refspread slurm
//! scenarios/ci.toml --tasks 3 --submit`, one task requeued mid-run, and the merged
//! runs.parquet compared byte for byte with a single-machine sweep. The cluster test skips, with
//! a line saying why, only where Slurm is not installed or we are not root (.ci/run installs
//! `slurm-wlm` and `munge`).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("refspread-slurm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_refspread"))
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr)
}

fn ci() -> PathBuf {
    root().join("scenarios/ci.toml")
}

/// A single-machine sweep of scenarios/ci.toml into `out`.
fn single_sweep(out: &Path) {
    let o = bin()
        .arg("sweep")
        .arg(ci())
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn scripts_run_by_hand_merge_to_the_single_sweep() {
    let d = tmpdir("scripts");
    let out = d.join("d");
    let o = bin()
        .arg("slurm")
        .arg(ci())
        .args(["--tasks", "3", "--time", "00:10:00", "--partition", "debug"])
        .arg("--sbatch-extra=--account=abc")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let msg = text(&o);
    assert!(
        msg.contains("4 runs in 3 tasks of 1–2 runs") && msg.contains("submit: jid=$(sbatch"),
        "{msg}"
    );
    let sweep = std::fs::read_to_string(out.join("sweep.sbatch")).unwrap();
    let merge = std::fs::read_to_string(out.join("merge.sbatch")).unwrap();
    let exe = Path::new(env!("CARGO_BIN_EXE_refspread"))
        .canonicalize()
        .unwrap();
    let abs_out = out.canonicalize().unwrap();
    for want in [
        "#SBATCH --array=1-3".to_string(),
        "#SBATCH --requeue".into(),
        "#SBATCH --time=00:10:00".into(),
        "#SBATCH --partition=debug".into(),
        "#SBATCH --account=abc".into(),
        "#SBATCH --job-name=refspread-ci".into(),
        format!(
            "exec {} sweep {} --name ci --shard \"${{K}}/${{N}}\" --threads 1 --resume --out {}/shards/\"${{K}}-of-${{N}}\"",
            exe.display(),
            ci().canonicalize().unwrap().display(),
            abs_out.display()
        ),
    ] {
        assert!(sweep.contains(&want), "sweep.sbatch lacks {want:?}:\n{sweep}");
    }
    let shards: Vec<String> = (1..=3)
        .map(|k| format!("{}/shards/{k}-of-3", abs_out.display()))
        .collect();
    let want = format!(
        "exec {} merge {} --out {}",
        exe.display(),
        shards.join(" "),
        abs_out.display()
    );
    assert!(
        merge.contains(&want),
        "merge.sbatch lacks {want:?}:\n{merge}"
    );
    assert!(merge.contains("#SBATCH --account=abc") && !merge.contains("--array"));
    // the scripts work as they are: each task by hand, then the merge
    let merge_early = Command::new("bash")
        .arg(out.join("merge.sbatch"))
        .output()
        .unwrap();
    assert!(!merge_early.status.success());
    assert!(
        text(&merge_early).contains("shards/1-of-3: no such folder"),
        "{}",
        text(&merge_early)
    );
    for k in 1..=3 {
        let o = Command::new("bash")
            .arg(out.join("sweep.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .output()
            .unwrap();
        assert!(o.status.success(), "task {k}: {}", text(&o));
        assert!(
            text(&o).contains(&format!("shard {k}/3 complete")),
            "{}",
            text(&o)
        );
    }
    let o = Command::new("bash")
        .arg(out.join("merge.sbatch"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    single_sweep(&d.join("single"));
    assert!(
        bytes(&out.join("runs.parquet")) == bytes(&d.join("single/runs.parquet")),
        "merged runs.parquet differs from the single sweep"
    );
    // the script refuses to run outside an array task
    let o = Command::new("bash")
        .arg(out.join("sweep.sbatch"))
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert!(!o.status.success() && text(&o).contains("expected to run as a Slurm array task"));
}

#[test]
fn bad_inputs_write_nothing_and_submit_needs_sbatch() {
    let d = tmpdir("bad");
    let run = |args: &[&str], out: &Path, path: Option<&str>| {
        let mut c = bin();
        c.arg("slurm").args(args).arg("--out").arg(out);
        if let Some(p) = path {
            c.env("PATH", p);
        }
        c.output().unwrap()
    };
    let ci = ci().display().to_string();
    let bad = d.join("bad.toml");
    std::fs::write(
        &bad,
        format!(
            "base = {:?}\nname = \"b\"\n[setup]\nbox_mass = [1.0, -2.0]\n",
            root().join("scenarios/thesis.toml").display().to_string()
        ),
    )
    .unwrap();
    let out = d.join("out");
    for (args, want) in [
        (
            vec![ci.as_str(), bad.to_str().unwrap(), "--tasks", "2"],
            "field `setup.box_mass`",
        ),
        (
            vec![ci.as_str(), "--tasks", "5"],
            "the sweep `ci` has 4 runs: expected at most 4 tasks",
        ),
        (
            vec![ci.as_str(), "--tasks", "0"],
            "expected at least one task",
        ),
        (
            vec![ci.as_str(), "--tasks", "2", "--time", "4h"],
            "expected HH:MM:SS",
        ),
        (
            vec![ci.as_str(), "--tasks", "2", "--sbatch-extra", "account=x"],
            "expected an sbatch option",
        ),
    ] {
        let o = run(&args, &out, None);
        assert!(!o.status.success(), "{args:?}");
        assert!(text(&o).contains(want), "{args:?}: {}", text(&o));
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    // a shard folder of another sweep in the way
    let other = out.join("shards/2-of-2");
    let o = bin()
        .args(["sweep", "--runner", "synthetic"])
        .arg(root().join("scenarios/thesis.toml"))
        .arg("--out")
        .arg(&other)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&[ci.as_str(), "--tasks", "2"], &out, None);
    assert!(
        !o.status.success() && text(&o).contains("2-of-2: holds another sweep"),
        "{}",
        text(&o)
    );
    assert!(!out.join("sweep.sbatch").exists());
    std::fs::remove_dir_all(&out).unwrap();
    // --submit without sbatch on PATH: a clear error, the scripts kept
    let o = run(
        &[ci.as_str(), "--tasks", "2", "--submit"],
        &out,
        Some("/nonexistent"),
    );
    assert!(!o.status.success());
    assert!(
        text(&o).contains("`sbatch` is not on PATH") && text(&o).contains("nothing was submitted"),
        "{}",
        text(&o)
    );
    assert!(out.join("sweep.sbatch").is_file() && out.join("merge.sbatch").is_file());
}

// ---------------------------------------------------------------------------------------------
// The one-node cluster

/// An executable by name on PATH or in the sbin folders (daemons live there).
fn find(prog: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/sbin", "/usr/bin"].map(PathBuf::from))
        .map(|d| d.join(prog))
        .find(|p| p.is_file())
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The daemons we started (stopped by pid, in reverse order, when dropped: also when the test
/// fails) and the jobs we submitted (cancelled first).
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
    jobs: Vec<String>,
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        let mut c = Cluster {
            dir: dir.to_path_buf(),
            conf: dir.join("slurm.conf"),
            daemons: Vec::new(),
            jobs: Vec::new(),
        };
        use std::os::unix::fs::PermissionsExt;
        let key_dir = dir.join("munge-key");
        let sock_dir = dir.join("munge");
        for (d, mode) in [(&key_dir, 0o700), (&sock_dir, 0o755)] {
            std::fs::create_dir_all(d).unwrap();
            std::fs::set_permissions(d, std::fs::Permissions::from_mode(mode)).unwrap();
        }
        let mut key = vec![0u8; 1024];
        std::fs::File::open("/dev/urandom")
            .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut key))
            .unwrap();
        let key_file = key_dir.join("munge.key");
        std::fs::File::create(&key_file)
            .unwrap()
            .write_all(&key)
            .unwrap();
        std::fs::set_permissions(&key_file, std::fs::Permissions::from_mode(0o400)).unwrap();
        let socket = sock_dir.join("munge.socket");
        c.spawn(
            "munged",
            Command::new(find("munged").unwrap())
                .arg("-F")
                .arg(format!("--key-file={}", key_file.display()))
                .arg(format!("--socket={}", socket.display()))
                .arg(format!(
                    "--pid-file={}",
                    sock_dir.join("munged.pid").display()
                ))
                .arg(format!(
                    "--log-file={}",
                    sock_dir.join("munged.log").display()
                ))
                .arg(format!(
                    "--seed-file={}",
                    sock_dir.join("munged.seed").display()
                ))
                .arg("--origin=127.0.0.1"),
        );
        c.wait_for("munged's socket", 20, || socket.exists());

        let host = String::from_utf8(Command::new("hostname").arg("-s").output().unwrap().stdout)
            .unwrap()
            .trim()
            .to_string();
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        for d in ["state", "spool", "log"] {
            std::fs::create_dir_all(dir.join(d)).unwrap();
        }
        let p = |s: &str| dir.join(s).display().to_string();
        let conf = format!(
            "# generated by tests/slurm.rs: a one-node cluster on 127.0.0.1\n\
             ClusterName=refspreadtest\n\
             SlurmctldHost={host}(127.0.0.1)\n\
             SlurmctldPort={ctld}\n\
             SlurmdPort={slurmd}\n\
             SlurmUser=root\n\
             SlurmdUser=root\n\
             AuthType=auth/munge\n\
             CredType=cred/munge\n\
             AuthInfo=socket={socket}\n\
             StateSaveLocation={state}\n\
             SlurmdSpoolDir={spool}\n\
             SlurmctldPidFile={ctldpid}\n\
             SlurmdPidFile={slurmdpid}\n\
             SlurmctldLogFile={ctldlog}\n\
             SlurmdLogFile={slurmdlog}\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_CPU\n\
             JobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\n\
             JobCompType=jobcomp/none\n\
             MpiDefault=none\n\
             ReturnToService=2\n\
             KillWait=5\n\
             MinJobAge=600\n\
             NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN\n\
             PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
            ctld = free_port(),
            slurmd = free_port(),
            socket = socket.display(),
            state = p("state"),
            spool = p("spool"),
            ctldpid = p("slurmctld.pid"),
            slurmdpid = p("slurmd.pid"),
            ctldlog = p("log/slurmctld.log"),
            slurmdlog = p("log/slurmd.log"),
        );
        std::fs::write(&c.conf, conf).unwrap();
        let conf = c.conf.clone();
        c.spawn(
            "slurmctld",
            Command::new(find("slurmctld").unwrap())
                .args(["-D", "-i", "-f"])
                .arg(&conf),
        );
        c.spawn(
            "slurmd",
            Command::new(find("slurmd").unwrap())
                .args(["-D", "-f"])
                .arg(&conf),
        );
        c.wait_for("the node to be idle", 60, || {
            c.slurm("sinfo", &["-h", "-o", "%T"])
                .is_ok_and(|s| s.trim() == "idle")
        });
        c
    }

    fn spawn(&mut self, name: &'static str, cmd: &mut Command) {
        let log = std::fs::File::create(self.dir.join(format!("{name}.out"))).unwrap();
        let child = cmd
            .env("SLURM_CONF", &self.conf)
            .stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        self.daemons.push((name, child));
    }

    /// A Slurm client command against this cluster: its stdout, or its error text.
    fn slurm(&self, prog: &str, args: &[&str]) -> Result<String, String> {
        let o = Command::new(find(prog).ok_or(format!("{prog} not found"))?)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .output()
            .map_err(|e| e.to_string())?;
        if o.status.success() {
            Ok(String::from_utf8_lossy(&o.stdout).to_string())
        } else {
            Err(text(&o))
        }
    }

    /// State and reason of a job (`RUNNING None`), while the controller knows it.
    fn state(&self, job: &str) -> String {
        self.slurm("squeue", &["-h", "-t", "all", "-j", job, "-o", "%T %r"])
            .unwrap_or_default()
            .trim()
            .to_string()
    }

    fn wait_for(&self, what: &str, secs: u64, mut ok: impl FnMut() -> bool) {
        let t0 = Instant::now();
        while !ok() {
            if t0.elapsed() > Duration::from_secs(secs) {
                panic!(
                    "timed out after {secs} s waiting for {what}\n{}",
                    self.logs()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The daemons' logs (for a failure message).
    fn logs(&self) -> String {
        let mut s = String::new();
        for f in [
            "munged.out",
            "slurmctld.out",
            "slurmd.out",
            "log/slurmctld.log",
            "log/slurmd.log",
        ] {
            let t = std::fs::read_to_string(self.dir.join(f)).unwrap_or_default();
            let tail: Vec<&str> = t.lines().rev().take(25).collect();
            s += &format!("--- {f} (last lines)\n");
            for l in tail.into_iter().rev() {
                s += l;
                s.push('\n');
            }
        }
        s
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if !self.jobs.is_empty() {
            let jobs: Vec<&str> = self.jobs.iter().map(String::as_str).collect();
            let _ = self.slurm("scancel", &jobs);
            std::thread::sleep(Duration::from_millis(500));
        }
        while let Some((name, mut child)) = self.daemons.pop() {
            let pid = child.id().to_string();
            let _ = Command::new("kill").args(["-TERM", &pid]).status();
            let t0 = Instant::now();
            loop {
                match child.try_wait() {
                    Ok(Some(_)) => break,
                    _ if t0.elapsed() > Duration::from_secs(10) => {
                        eprintln!("{name} (pid {pid}) did not stop on SIGTERM: killed");
                        let _ = child.kill();
                        let _ = child.wait();
                        break;
                    }
                    _ => std::thread::sleep(Duration::from_millis(50)),
                }
            }
        }
    }
}

/// Why the cluster test cannot run here, if it cannot.
fn cannot_run() -> Option<String> {
    let uid = Command::new("id").arg("-u").output().ok()?;
    if String::from_utf8_lossy(&uid.stdout).trim() != "0" {
        return Some(
            "not root (the test's slurmctld, slurmd and munged run as root, with SlurmUser=root)"
                .into(),
        );
    }
    let missing: Vec<&str> = [
        "munged",
        "slurmctld",
        "slurmd",
        "sbatch",
        "squeue",
        "scontrol",
        "sinfo",
        "scancel",
    ]
    .into_iter()
    .filter(|p| find(p).is_none())
    .collect();
    (!missing.is_empty()).then(|| {
        format!(
            "{} not installed (Debian: apt-get install slurm-wlm munge; .ci/run does)",
            missing.join(", ")
        )
    })
}

/// The `refspread: task K/N, attempt A` blocks of a task's log, with each attempt's closing
/// `N/M runs run now (S skipped)` as (ran, skipped), if it got that far.
fn attempts(log: &str) -> Vec<Option<(usize, usize)>> {
    let mut v: Vec<Option<(usize, usize)>> = Vec::new();
    for l in log.lines() {
        if l.starts_with("refspread: task ") {
            v.push(None);
        } else if let Some(rest) = l.strip_prefix("sweep `ci`: ") {
            let ran: usize = rest.split('/').next().unwrap().parse().unwrap();
            let skipped: usize = rest
                .split('(')
                .nth(1)
                .and_then(|x| x.split(' ').next())
                .unwrap()
                .parse()
                .unwrap();
            *v.last_mut().expect("a closing line before any attempt") = Some((ran, skipped));
        }
    }
    v
}

#[test]
fn slurm_job_array_on_a_one_node_cluster_with_a_requeue() {
    if let Some(why) = cannot_run() {
        say(&format!(
            "skipped: the one-node Slurm cluster test, because {why}"
        ));
        return;
    }
    let t_test = Instant::now();
    let d = tmpdir("cluster");
    single_sweep(&d.join("single"));
    let cluster = Cluster::start(&d.join("cluster"));
    let mut cluster = cluster;
    let t_up = t_test.elapsed();

    let out = d.join("d");
    let o = bin()
        .arg("slurm")
        .arg(ci())
        .args(["--tasks", "3", "--submit", "--out"])
        .arg(&out)
        .env("SLURM_CONF", &cluster.conf)
        .output()
        .unwrap();
    let msg = text(&o);
    assert!(o.status.success(), "{msg}\n{}", cluster.logs());
    let ids: Vec<String> = msg
        .lines()
        .find(|l| l.starts_with("submitted: array job "))
        .unwrap_or_else(|| panic!("no job ids in:\n{msg}"))
        .split(' ')
        .filter(|w| !w.is_empty() && w.chars().all(|c| c.is_ascii_digit()))
        .map(String::from)
        .collect();
    let [array, merge] = <[String; 2]>::try_from(ids.clone())
        .unwrap_or_else(|_| panic!("expected two job ids in:\n{msg}"));
    cluster.jobs = ids;
    assert!(msg.contains(&format!("squeue -j {array},{merge}")), "{msg}");

    // Requeue task 3 (runs 2 and 3) as soon as its sweep has started.
    let task = format!("{array}_3");
    let shard3 = out.join("shards/3-of-3");
    cluster.wait_for("task 3 to start its sweep", 90, || {
        shard3.join("manifest.json").is_file()
    });
    let t_rq = Instant::now();
    cluster
        .slurm("scontrol", &["requeue", &task])
        .unwrap_or_else(|e| panic!("scontrol requeue {task}: {e}"));
    // Slurm holds a requeued job (BeginTime, about two minutes); let it start again now.
    let (mut released, mut requeued) = (None, false);
    cluster.wait_for("the requeued task to start again", 60, || {
        let s = cluster.state(&task);
        // the requeue is done once the task is pending again (it may show as completing first)
        requeued |= s.starts_with("PENDING");
        if s == "PENDING BeginTime"
            && released.is_none_or(|t: Instant| t.elapsed() > Duration::from_secs(2))
        {
            let _ = cluster.slurm(
                "scontrol",
                &["update", &format!("JobId={task}"), "StartTime=now"],
            );
            released = Some(Instant::now());
        }
        requeued && (s.starts_with("RUNNING") || s.starts_with("COMPLETED"))
    });
    let t_restart = t_rq.elapsed();
    cluster.wait_for("the requeued task to finish", 60, || {
        cluster.state(&task).starts_with("COMPLETED")
    });
    let t_requeue = t_rq.elapsed();
    let mut last = String::new();
    cluster.wait_for("the merge job", 90, || {
        last = cluster.state(&merge);
        if [
            "FAILED",
            "CANCELLED",
            "TIMEOUT",
            "OUT_OF_MEMORY",
            "NODE_FAIL",
        ]
        .iter()
        .any(|s| last.starts_with(s))
            || last.contains("DependencyNeverSatisfied")
        {
            panic!(
                "merge job {merge}: {last}\n{}\n{}",
                logs_of(&out),
                cluster.logs()
            );
        }
        last.starts_with("COMPLETED")
    });
    let t_total = t_test.elapsed();

    // The merged tables are a single sweep's.
    assert!(
        bytes(&out.join("runs.parquet")) == bytes(&d.join("single/runs.parquet")),
        "the Slurm sweep's runs.parquet differs from the single-machine sweep's\n{}",
        logs_of(&out)
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["status"], "complete");
    assert_eq!(m["runs"], 4);
    assert_eq!(m["merged_from"].as_array().unwrap().len(), 3);
    assert!(out.join("timing.parquet").is_file());
    for k in 1..=3 {
        let log = std::fs::read_to_string(out.join(format!("logs/sweep-{array}_{k}.out"))).unwrap();
        assert!(log.contains(&format!("shard {k}/3 complete")), "{log}");
    }

    // The requeued task ran twice; its second attempt re-ran exactly the runs the first had
    // not written.
    let log = std::fs::read_to_string(out.join(format!("logs/sweep-{array}_3.out"))).unwrap();
    let a = attempts(&log);
    assert_eq!(a.len(), 2, "expected two attempts of task 3:\n{log}");
    let (ran, skipped) =
        a[1].unwrap_or_else(|| panic!("the second attempt did not finish:\n{log}"));
    assert_eq!(ran + skipped, 2, "{log}");
    let killed_mid_run = a[0].is_none();
    if killed_mid_run {
        assert_eq!((ran, skipped), (2, 0), "{log}");
        assert!(log.contains("DUE TO JOB REQUEUE"), "{log}");
    } else {
        assert_eq!((ran, skipped), (0, 2), "{log}");
    }
    say(&format!(
        "slurm cluster test: cluster up in {:.1} s; requeue of task 3 ({}): back running after {:.1} s (Slurm's requeue hold lifted with `scontrol update StartTime=now`), done {:.1} s after the requeue, {ran} of its 2 runs re-done; whole test {:.1} s",
        t_up.as_secs_f64(),
        if killed_mid_run {
            "killed mid-run"
        } else {
            "it had finished before the requeue reached it"
        },
        t_restart.as_secs_f64(),
        t_requeue.as_secs_f64(),
        t_total.as_secs_f64()
    ));
    drop(cluster);
}

/// A line on the terminal also when the test harness captures the test's output (libtest
/// captures `println!`/`eprintln!`, not writes to the stderr handle).
fn say(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

fn logs_of(out: &Path) -> String {
    let mut s = String::new();
    if let Ok(rd) = std::fs::read_dir(out.join("logs")) {
        for e in rd.flatten() {
            s += &format!(
                "--- {}\n{}",
                e.path().display(),
                std::fs::read_to_string(e.path()).unwrap_or_default()
            );
        }
    }
    s
}
