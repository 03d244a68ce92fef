//! Nothing lost, nothing silent: one writer per results folder (a second one refused at once,
//! naming the holder; stale locks taken over), a failed write is an error and `--resume`
//! completes the folder, a kill loses at most the cells in flight, `--resume` re-does exactly
//! what is missing or incomplete, a full disk (a small tmpfs, as root), renamed fields.

use refspread::polars::prelude::*;
use refspread::scenario::ScenarioFile;
use refspread::sweep::lock::{FolderLock, Holder, LOCK_FILE, STALE_AFTER};
use refspread::sweep::synthetic::SyntheticRunner;
use refspread::sweep::{self, NotWritten, RunOutput, RunSpec, Runner};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant, SystemTime};

mod common;
use common::{bytes, manifest, opts, plan, root, tmpdir};

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .map(|e| e.file_name().to_string_lossy().to_string())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Waits (up to 60 s) until `cond` holds.
fn wait_for(what: &str, cond: impl Fn() -> bool) {
    let t = Instant::now();
    while !cond() {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The synthetic runner, with runs from `from` on held until the gate opens; `before(i)` is
/// called at the start of run `i` (to break things mid-sweep).
struct Gated {
    from: usize,
    open: Mutex<bool>,
    cv: Condvar,
    blocked: AtomicUsize,
    before: Box<dyn Fn(usize) + Sync + Send>,
}

impl Gated {
    fn new(from: usize) -> Arc<Gated> {
        Self::with(from, |_| {})
    }

    fn with(from: usize, before: impl Fn(usize) + Sync + Send + 'static) -> Arc<Gated> {
        Arc::new(Gated {
            from,
            open: Mutex::new(false),
            cv: Condvar::new(),
            blocked: AtomicUsize::new(0),
            before: Box::new(before),
        })
    }

    fn release(&self) {
        *self.open.lock().unwrap() = true;
        self.cv.notify_all();
    }
}

impl Runner for Gated {
    fn run(&self, spec: &RunSpec, want_trace: bool) -> anyhow::Result<RunOutput> {
        (self.before)(spec.run_index);
        if spec.run_index >= self.from {
            self.blocked.fetch_add(1, Ordering::SeqCst);
            let mut open = self.open.lock().unwrap();
            while !*open {
                open = self.cv.wait(open).unwrap();
            }
        }
        SyntheticRunner::default().run(spec, want_trace)
    }
}

/// A runner shared by a test and the sweep thread it starts.
struct Shared(Arc<Gated>);

impl Runner for Shared {
    fn run(&self, spec: &RunSpec, want_trace: bool) -> anyhow::Result<RunOutput> {
        self.0.run(spec, want_trace)
    }
}

#[test]
fn a_second_writer_is_refused_at_once_naming_the_holder_and_the_folder_is_untouched() {
    let d = tmpdir("two-writers");
    let plan = Arc::new(plan(&d));
    let out = d.join("out");
    let gate = Gated::new(40);
    let first = {
        let (plan, out, gate) = (plan.clone(), out.clone(), gate.clone());
        std::thread::spawn(move || sweep::run_sweep(&plan, &Shared(gate), &opts(&out, 2)))
    };
    wait_for("the first sweep to hold its runs", || {
        gate.blocked.load(Ordering::SeqCst) == 2
    });
    let before: Vec<String> = files(&out.join("parts"));
    let t = Instant::now();
    for resume in [false, true] {
        let mut o = opts(&out, 1);
        o.resume = resume;
        let e = format!(
            "{:#}",
            sweep::run_sweep(&plan, &SyntheticRunner::default(), &o).unwrap_err()
        );
        assert!(
            e.contains("another writer holds this results folder")
                && e.contains(&format!("pid {} on host", std::process::id()))
                && e.contains("started 20")
                && e.contains("nothing was written"),
            "{e}"
        );
    }
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    assert_eq!(
        files(&out.join("parts")),
        before,
        "the refused writer touched the parts"
    );
    // the merge of a folder being written is refused too
    let e = format!(
        "{:#}",
        sweep::merge(std::slice::from_ref(&out), &d.join("merged")).unwrap_err()
    );
    assert!(
        e.contains("another writer holds this results folder"),
        "{e}"
    );
    gate.release();
    let s = first.join().unwrap().unwrap();
    assert_eq!((s.ran, s.status), (210, sweep::SweepStatus::Complete));
    assert!(!out.join(LOCK_FILE).exists(), "the lock outlived its sweep");
    // the folder is free again
    let mut o = opts(&out, 2);
    o.resume = true;
    assert_eq!(
        sweep::run_sweep(&plan, &SyntheticRunner::default(), &o)
            .unwrap()
            .skipped,
        210
    );
}

/// A lock file of `h`, last written `age` ago.
fn plant_lock(dir: &Path, h: &Holder, age: Duration) {
    let p = dir.join(LOCK_FILE);
    std::fs::write(&p, serde_json::to_string_pretty(h).unwrap()).unwrap();
    let f = std::fs::OpenOptions::new().write(true).open(&p).unwrap();
    f.set_modified(SystemTime::now() - age).unwrap();
}

fn holder(pid: u32, host: &str, boot: Option<String>) -> Holder {
    Holder {
        pid,
        host: host.into(),
        boot_id: boot,
        pid_start: None,
        start_time: "2026-01-01T00:00:00Z".into(),
        command: "refspread sweep x.toml".into(),
        token: "0123456789abcdef".into(),
    }
}

#[test]
fn stale_locks_are_taken_over_live_ones_refused() {
    let d = tmpdir("stale");
    let host = refspread::host::hostname();
    let boot = refspread::host::boot_id();
    // a process of this host that no longer runs (started and reaped)
    let mut child = Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    let mut cases: Vec<(&str, Holder, Duration, bool)> = vec![
        (
            "dead pid, this host",
            holder(dead, &host, boot.clone()),
            Duration::ZERO,
            true,
        ),
        (
            "live pid, this host",
            holder(std::process::id(), &host, boot.clone()),
            STALE_AFTER * 2,
            false,
        ),
        (
            "another host, fresh heartbeat",
            holder(1, "node-elsewhere", None),
            Duration::from_secs(5),
            false,
        ),
        (
            "another host, no heartbeat",
            holder(1, "node-elsewhere", None),
            STALE_AFTER + Duration::from_secs(30),
            true,
        ),
    ];
    if boot.is_some() {
        let h = holder(std::process::id(), &host, Some("another-boot".into()));
        cases.push(("this host, another boot", h, Duration::ZERO, true));
    }
    for (what, h, age, stale) in cases {
        let dir = d.join(what.replace([' ', ','], "-"));
        std::fs::create_dir_all(&dir).unwrap();
        plant_lock(&dir, &h, age);
        match FolderLock::acquire(&dir, "test") {
            Ok(lock) => {
                assert!(stale, "{what}: a live lock was taken over");
                let now: Holder =
                    serde_json::from_str(&std::fs::read_to_string(dir.join(LOCK_FILE)).unwrap())
                        .unwrap();
                assert_eq!(now.pid, std::process::id(), "{what}");
                drop(lock);
                assert!(!dir.join(LOCK_FILE).exists(), "{what}: not released");
            }
            Err(e) => {
                let e = format!("{e:#}");
                assert!(!stale, "{what}: a stale lock was refused: {e}");
                assert!(
                    e.contains(&format!("pid {} on host {}", h.pid, h.host))
                        && e.contains("started 2026-01-01T00:00:00Z"),
                    "{what}: {e}"
                );
                if h.host != host {
                    assert!(e.contains("last heartbeat"), "{what}: {e}");
                }
            }
        }
    }
    // an unreadable lock (a writer killed while creating it): taken over once it is old
    let dir = d.join("torso");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(LOCK_FILE), b"{\"pid\": 12").unwrap();
    let f = std::fs::OpenOptions::new()
        .write(true)
        .open(dir.join(LOCK_FILE))
        .unwrap();
    f.set_modified(SystemTime::now() - STALE_AFTER * 2).unwrap();
    drop(FolderLock::acquire(&dir, "test").unwrap());
    // a takeover in progress elsewhere: refused, not raced
    let dir = d.join("takeover");
    std::fs::create_dir_all(&dir).unwrap();
    plant_lock(&dir, &holder(dead, &host, boot.clone()), Duration::ZERO);
    std::fs::write(dir.join(format!("{LOCK_FILE}.takeover")), b"").unwrap();
    let e = format!("{:#}", FolderLock::acquire(&dir, "test").err().unwrap());
    assert!(e.contains("another process is taking the lock over"), "{e}");
}

#[test]
fn the_heartbeat_moves_the_lock_and_notices_when_it_is_taken() {
    let d = tmpdir("heartbeat");
    let p = d.join(LOCK_FILE);
    let lock = FolderLock::acquire_every(&d, "test", Duration::from_millis(20)).unwrap();
    let old = SystemTime::now() - Duration::from_secs(3600);
    std::fs::OpenOptions::new()
        .write(true)
        .open(&p)
        .unwrap()
        .set_modified(old)
        .unwrap();
    wait_for("a heartbeat", || {
        std::fs::metadata(&p).unwrap().modified().unwrap() > old + Duration::from_secs(60)
    });
    assert!(!lock.lost());
    // another writer took the folder over (this one was thought dead)
    let other = holder(1, "node-elsewhere", None);
    std::fs::write(&p, serde_json::to_string(&other).unwrap()).unwrap();
    wait_for("the loss to be noticed", || lock.lost());
    drop(lock);
    assert!(p.exists(), "the new holder's lock was removed");
}

#[test]
fn a_kill_loses_at_most_the_cells_in_flight() {
    let d = tmpdir("kill-loss");
    let plan = Arc::new(plan(&d));
    let full = d.join("full");
    sweep::run_sweep(&plan, &SyntheticRunner::default(), &opts(&full, 2)).unwrap();
    // both workers stopped inside their cells (runs 68, 69 of cell 68–71 finished, run 70 held;
    // run 72 held): a copy of the folder now is what a kill -9 at this instant leaves
    let threads = 2;
    let from = 70;
    let gate = Gated::new(from);
    let out = d.join("out");
    let sweep_thread = {
        let (plan, out, gate) = (plan.clone(), out.clone(), gate.clone());
        std::thread::spawn(move || sweep::run_sweep(&plan, &Shared(gate), &opts(&out, threads)))
    };
    wait_for("both workers to hold a run", || {
        gate.blocked.load(Ordering::SeqCst) == threads
    });
    let killed = d.join("killed");
    std::fs::create_dir_all(killed.join("parts")).unwrap();
    std::fs::copy(out.join("manifest.json"), killed.join("manifest.json")).unwrap();
    for f in files(&out.join("parts")) {
        std::fs::copy(out.join("parts").join(&f), killed.join("parts").join(&f)).unwrap();
    }
    gate.release();
    sweep_thread.join().unwrap().unwrap();
    let mut o = opts(&killed, 1);
    o.resume = true;
    let s = sweep::run_sweep(&plan, &SyntheticRunner::default(), &o).unwrap();
    let lost = from - s.skipped;
    assert!(
        lost <= threads * sweep::parts::CELL,
        "{} of the {from} finished runs kept: {lost} lost",
        s.skipped
    );
    assert_eq!(s.skipped + s.ran, 210);
    assert!(bytes(&killed.join("runs.parquet")) == bytes(&full.join("runs.parquet")));
    // the pieces were consolidated into the chunk parts of a single sweep
    assert_eq!(files(&killed.join("parts")), files(&full.join("parts")));
}

#[test]
fn resume_redoes_exactly_what_is_missing_or_incomplete() {
    let d = tmpdir("repair");
    let plan = plan(&d);
    let full = d.join("full");
    let mut o = opts(&full, 2);
    o.traces = true;
    sweep::run_sweep(&plan, &SyntheticRunner::default(), &o).unwrap();
    let want_runs = bytes(&full.join("runs.parquet"));
    let trace = |i: usize| full.join("traces").join(format!("run-{i:06}.parquet"));
    let want_trace = bytes(&trace(100));
    // damage: a truncated part, a part without its timing half, a missing and a truncated
    // trace, a missing table, a stray piece inside a finished part
    let runs2 = full.join("parts/runs-000002.parquet");
    let half = bytes(&runs2)[..1000].to_vec();
    std::fs::write(&runs2, half).unwrap();
    std::fs::remove_file(full.join("parts/timing-000004.parquet")).unwrap();
    std::fs::remove_file(trace(100)).unwrap();
    let t7 = bytes(&trace(7));
    std::fs::write(trace(7), &t7[..t7.len() / 2]).unwrap();
    std::fs::remove_file(full.join("runs.parquet")).unwrap();
    std::fs::copy(
        full.join("parts/runs-000000.parquet"),
        full.join("parts/runs-000000-000000-000004.parquet"),
    )
    .unwrap();
    // chunk 5 only in two pieces, as a kill between their writes and the consolidation leaves it
    for table in ["runs", "timing"] {
        let whole = full.join(format!("parts/{table}-000005.parquet"));
        let df = refspread::output::read_parquet(&whole).unwrap();
        for (a, n) in [(160, 16), (176, 16)] {
            let mut piece = df.slice((a - 160) as i64, n);
            let f = std::fs::File::create(
                full.join(format!("parts/{table}-000005-{a:06}-{:06}.parquet", a + n)),
            )
            .unwrap();
            ParquetWriter::new(f).finish(&mut piece).unwrap();
        }
        std::fs::remove_file(whole).unwrap();
    }
    // a resume without --traces keeps the sweep's traces (its manifest says so)
    let mut o = opts(&full, 2);
    o.resume = true;
    let s = sweep::run_sweep(&plan, &SyntheticRunner::default(), &o).unwrap();
    assert_eq!((s.ran, s.retraced, s.skipped), (64, 2, 146), "{s:?}");
    assert_eq!(s.status, sweep::SweepStatus::Complete);
    assert!(bytes(&full.join("runs.parquet")) == want_runs);
    assert!(bytes(&trace(100)) == want_trace);
    assert_eq!(files(&full.join("traces")).len(), 210);
    assert!(!full
        .join("parts/runs-000000-000000-000004.parquet")
        .exists());
    // parts but no manifest: a resume cannot tell whose they are
    std::fs::remove_file(full.join("manifest.json")).unwrap();
    let e = format!(
        "{:#}",
        sweep::run_sweep(&plan, &SyntheticRunner::default(), &o).unwrap_err()
    );
    assert!(e.contains("has parts but no manifest.json"), "{e}");
}

#[test]
fn a_failed_write_stops_the_sweep_as_an_error_and_resume_completes_it() {
    let d = tmpdir("failed-write");
    let plan = Arc::new(plan(&d));
    let full = d.join("full");
    let mut o = opts(&full, 2);
    o.traces = true;
    sweep::run_sweep(&plan, &SyntheticRunner::default(), &o).unwrap();
    for (what, broken) in [("traces", "traces"), ("parts", "parts")] {
        let out = d.join(format!("out-{what}"));
        // at run 50 the folder's `traces` (or `parts`) becomes a file: every later write fails
        let gate = Gated::with(usize::MAX, {
            let dir = out.join(broken);
            let aside = out.join(format!("{broken}.aside"));
            let once = Mutex::new(());
            move |i| {
                let _one = once.lock().unwrap();
                if i == 50 && !aside.exists() {
                    std::fs::rename(&dir, &aside).unwrap();
                    std::fs::write(&dir, b"not a folder").unwrap();
                }
            }
        });
        let mut o = opts(&out, 2);
        o.traces = true;
        let e = sweep::run_sweep(&plan, &Shared(gate), &o).unwrap_err();
        let nw = e.downcast_ref::<NotWritten>().expect("a NotWritten error");
        let msg = format!("{e:#}");
        assert!(
            msg.contains("not written")
                && msg.contains(&format!("{broken}/"))
                && msg.contains("--resume"),
            "{msg}"
        );
        assert!(!nw.summary.not_written.is_empty() && nw.summary.ran < 210);
        assert_eq!(nw.summary.status, sweep::SweepStatus::Incomplete);
        let m = manifest(&out);
        assert_eq!(m["status"], "incomplete");
        assert!(!m["not_written"].as_array().unwrap().is_empty());
        assert!(!out.join("runs.parquet").exists() && !out.join("timing.parquet").exists());
        // the cause fixed, a resume completes the folder
        std::fs::remove_file(out.join(broken)).unwrap();
        std::fs::rename(out.join(format!("{broken}.aside")), out.join(broken)).unwrap();
        let mut o = opts(&out, 2);
        o.resume = true;
        let s = sweep::run_sweep(&plan, &SyntheticRunner::default(), &o).unwrap();
        assert_eq!(s.status, sweep::SweepStatus::Complete, "{what}");
        assert!(
            bytes(&out.join("runs.parquet")) == bytes(&full.join("runs.parquet")),
            "{what}"
        );
        assert_eq!(
            files(&out.join("traces")),
            files(&full.join("traces")),
            "{what}"
        );
        assert!(manifest(&out).get("not_written").is_none());
        for dir in [out.clone(), out.join("parts"), out.join("traces")] {
            assert!(
                files(&dir).iter().all(|f| !f.contains(".tmp-")),
                "{what}: temp files left in {}",
                dir.display()
            );
        }
    }
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_refspread"))
}

#[test]
fn cli_a_second_sweep_is_refused_and_a_killed_one_is_taken_over() {
    let d = tmpdir("cli-two");
    let out = d.join("out");
    let args = |resume: bool| {
        let mut c = bin();
        c.current_dir(root()).args([
            "sweep",
            "scenarios/perturbations.toml",
            "--runner",
            "synthetic",
            "--synthetic-delay-ms",
            "20",
            "--threads",
            "2",
            "--out",
        ]);
        c.arg(&out);
        if resume {
            c.arg("--resume");
        }
        c
    };
    let mut first = args(false).stderr(Stdio::null()).spawn().unwrap();
    wait_for("the first sweep's parts", || {
        !files(&out.join("parts")).is_empty()
    });
    let t = Instant::now();
    let second = args(false).output().unwrap();
    let e = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{e}");
    assert!(t.elapsed() < Duration::from_secs(5));
    assert!(
        e.contains(&format!(
            "another writer holds this results folder: pid {} on host",
            first.id()
        )),
        "{e}"
    );
    first.kill().unwrap();
    first.wait().unwrap();
    let again = args(true).output().unwrap();
    let e = String::from_utf8_lossy(&again.stderr);
    assert!(again.status.success(), "{e}");
    assert!(
        e.contains("taking over the stale lock") && e.contains("no longer runs"),
        "{e}"
    );
    let reference = d.join("reference");
    let st = bin()
        .current_dir(root())
        .args([
            "sweep",
            "scenarios/perturbations.toml",
            "--runner",
            "synthetic",
            "--out",
        ])
        .arg(&reference)
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    assert!(bytes(&out.join("runs.parquet")) == bytes(&reference.join("runs.parquet")));
}

/// Unmounts a tmpfs when dropped.
struct Mount(PathBuf);

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_is_an_error_naming_what_was_not_written_and_resume_completes_it() {
    let d = tmpdir("full-disk");
    let mnt = d.join("mnt");
    std::fs::create_dir_all(&mnt).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=600k", "tmpfs"])
        .arg(&mnt)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!(
            "skipped: the full-disk test needs a 600 kB tmpfs, and mounting one failed (not root?)"
        );
        return;
    }
    let _guard = Mount(mnt.clone());
    let out = mnt.join("ci");
    let sweep_cmd = |out: &Path, resume: bool| {
        let mut c = bin();
        c.current_dir(root())
            .args([
                "sweep",
                "scenarios/ci.toml",
                "--traces",
                "--threads",
                "2",
                "--out",
            ])
            .arg(out);
        if resume {
            c.arg("--resume");
        }
        c.output().unwrap()
    };
    let r = sweep_cmd(&out, false);
    let e = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{e}");
    assert!(
        e.contains("not written")
            && e.contains("traces/run-")
            && e.contains("No space left on device")
            && e.contains("--resume"),
        "{e}"
    );
    assert!(
        e.contains("outputs not written") || e.contains("output not written"),
        "{e}"
    );
    assert!(!out.join("runs.parquet").exists() && !out.join("timing.parquet").exists());
    for dir in [out.clone(), out.join("parts"), out.join("traces")] {
        assert!(
            files(&dir).iter().all(|f| !f.contains(".tmp-")),
            "temp files in {}",
            dir.display()
        );
    }
    // space freed: the resume completes the folder as one uninterrupted sweep writes it
    let st = Command::new("mount")
        .args(["-o", "remount,size=64m"])
        .arg(&mnt)
        .status()
        .unwrap();
    assert!(st.success());
    let r = sweep_cmd(&out, true);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let reference = d.join("reference");
    assert!(sweep_cmd(&reference, false).status.success());
    assert!(bytes(&out.join("runs.parquet")) == bytes(&reference.join("runs.parquet")));
    assert_eq!(files(&out.join("traces")), files(&reference.join("traces")));
}

#[test]
fn a_renamed_field_names_its_replacement() {
    let text = format!(
        "base = {:?}\nname = \"x\"\n[setup]\ncontact_skin = 0.001\n",
        root().join("scenarios/thesis.toml").display().to_string()
    );
    let e = format!("{:#}", ScenarioFile::parse(&text, "old.toml").unwrap_err());
    assert!(
        e.starts_with(
            "old.toml:4:1: field `setup.contact_skin`: was renamed `setup.contact_margin`"
        ),
        "{e}"
    );
    for (old, change) in refspread::scenario::renamed::CHANGED {
        assert_eq!(refspread::scenario::renamed::lookup(old), Some(*change));
    }
}
