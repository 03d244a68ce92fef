//! One writer per results folder: `<folder>/sweep.lock`, created exclusively (`O_EXCL`, which
//! NFS v3+ and Lustre honour) by a sweep or merge and held for its whole life. It names the
//! holder (pid, host, boot id, the pid's start, start time, command line) and carries a random
//! token; a heartbeat thread rewrites it in place every [`HEARTBEAT`], which moves its
//! modification time, and stops the sweep if the file no longer carries its token.
//!
//! A second writer reads the lock and is refused at once, with the holder named, unless the
//! holder is dead:
//! - on the same host and boot, the holder's pid no longer runs, or runs a process that started
//!   at another instant (a reused pid): dead at once;
//! - on the same host under another boot id: dead (the machine rebooted since);
//! - on another host, where a pid cannot be checked: dead when the lock's modification time is
//!   more than [`STALE_AFTER`] behind the folder's file system clock (the modification time of
//!   a probe file written there now), so the two hosts' clocks need not agree.
//!
//! A dead holder's lock is taken over under a second exclusive file (`sweep.lock.takeover`):
//! the one process that creates it checks that the lock still carries the dead holder's token,
//! removes it and creates its own; every other contender is refused meanwhile.

use crate::host::{boot_id, hostname, now_utc, process_alive, process_start};
use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, SystemTime};

/// The lock file of a results folder.
pub const LOCK_FILE: &str = "sweep.lock";
/// How often the holder rewrites its lock.
pub const HEARTBEAT: Duration = Duration::from_secs(10);
/// A lock of another host not rewritten for this long is stale (six missed heartbeats).
pub const STALE_AFTER: Duration = Duration::from_secs(60);

/// Who holds a lock (the content of `sweep.lock`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Holder {
    pub pid: u32,
    pub host: String,
    #[serde(default)]
    pub boot_id: Option<String>,
    /// The pid's start in clock ticks since boot ([`process_start`]).
    #[serde(default)]
    pub pid_start: Option<u64>,
    pub start_time: String,
    pub command: String,
    pub token: String,
}

impl Holder {
    fn me(command: &str) -> Holder {
        let pid = std::process::id();
        let nanos = SystemTime::now()
            .duration_since(SystemTime::UNIX_EPOCH)
            .unwrap_or_default()
            .as_nanos() as u64;
        let token = crate::rng::mix(
            nanos,
            ((pid as u64) << 32) ^ crate::rng::fnv1a(command.as_bytes()),
        );
        Holder {
            pid,
            host: hostname(),
            boot_id: boot_id(),
            pid_start: process_start(pid),
            start_time: now_utc(),
            command: command.to_string(),
            token: format!("{token:016x}"),
        }
    }

    /// `pid 123 on host node7, started 2025-01-01T00:00:00Z (refspread sweep …)`.
    pub fn describe(&self) -> String {
        format!(
            "pid {} on host {}, started {} ({})",
            self.pid, self.host, self.start_time, self.command
        )
    }
}

/// Whether a lock's holder still runs.
#[derive(Debug, PartialEq)]
enum Liveness {
    Alive(String),
    Dead(String),
}

/// How long ago (by the folder's file system clock) `path` was last written.
fn age(dir: &Path, path: &Path) -> Result<Duration> {
    let then = std::fs::metadata(path)?.modified()?;
    let probe = dir.join(format!(
        ".{LOCK_FILE}.probe-{}-{}",
        hostname(),
        std::process::id()
    ));
    std::fs::write(&probe, b"probe")
        .with_context(|| format!("cannot write {}", probe.display()))?;
    let now = std::fs::metadata(&probe).and_then(|m| m.modified());
    let _ = std::fs::remove_file(&probe);
    Ok(now?.duration_since(then).unwrap_or_default())
}

fn liveness(dir: &Path, lock: &Path, h: &Holder) -> Result<Liveness> {
    if h.host == hostname() {
        let same_boot = match (&h.boot_id, boot_id()) {
            (Some(a), Some(b)) => *a == b,
            _ => true,
        };
        if !same_boot {
            return Ok(Liveness::Dead("its host rebooted since".into()));
        }
        match process_alive(h.pid, h.pid_start) {
            Some(true) => return Ok(Liveness::Alive("it is running".into())),
            Some(false) => return Ok(Liveness::Dead(format!("process {} no longer runs", h.pid))),
            None => {}
        }
    }
    let a = age(dir, lock)?;
    Ok(if a > STALE_AFTER {
        Liveness::Dead(format!("no heartbeat for {} s", a.as_secs()))
    } else {
        Liveness::Alive(format!("last heartbeat {} s ago", a.as_secs()))
    })
}

/// The exclusive lock of one results folder, released when dropped.
pub struct FolderLock {
    path: PathBuf,
    token: String,
    lost: Arc<AtomicBool>,
    stop: Option<mpsc::Sender<()>>,
    heartbeat: Option<std::thread::JoinHandle<()>>,
}

fn read_holder(path: &Path) -> Result<Option<Holder>, std::io::Error> {
    let text = std::fs::read_to_string(path)?;
    Ok(serde_json::from_str(&text).ok())
}

fn create(path: &Path, h: &Holder) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)?;
    let text = serde_json::to_string_pretty(h).map_err(std::io::Error::other)? + "\n";
    let done = f.write_all(text.as_bytes()).and_then(|()| f.sync_all());
    if done.is_err() {
        let _ = std::fs::remove_file(path);
    }
    done
}

/// Removes the takeover file when dropped.
struct Takeover(PathBuf);

impl Drop for Takeover {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

impl FolderLock {
    /// Lock `dir` (which must exist) for `command`, or refuse naming the holder.
    pub fn acquire(dir: &Path, command: &str) -> Result<FolderLock> {
        Self::acquire_every(dir, command, HEARTBEAT)
    }

    /// [`FolderLock::acquire`] with another heartbeat period (tests).
    pub fn acquire_every(dir: &Path, command: &str, heartbeat: Duration) -> Result<FolderLock> {
        let path = dir.join(LOCK_FILE);
        let me = Holder::me(command);
        let refuse = |h: &Holder, why: &str| {
            anyhow!(
                "{}: another writer holds this results folder: {} — {why}; wait for it to finish, or use another --out (its lock: {}); nothing was written",
                dir.display(),
                h.describe(),
                path.display()
            )
        };
        for _ in 0..20 {
            match create(&path, &me) {
                Ok(()) => return Ok(FolderLock::hold(path, me.token, heartbeat)),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(anyhow!("cannot create {}: {e}", path.display())),
            }
            let held = match read_holder(&path) {
                Ok(h) => h,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(anyhow!("cannot read {}: {e}", path.display())),
            };
            let Some(held) = held else {
                // being written by its creator, or a torso of a writer killed while creating it
                if age(dir, &path)? > STALE_AFTER {
                    Self::take_over(dir, &path, None)?;
                } else {
                    std::thread::sleep(Duration::from_millis(100));
                }
                continue;
            };
            match liveness(dir, &path, &held)? {
                Liveness::Alive(why) => return Err(refuse(&held, &why)),
                Liveness::Dead(why) => {
                    eprintln!(
                        "note: {}: taking over the stale lock of {} ({why})",
                        dir.display(),
                        held.describe()
                    );
                    if let Err(e) = Self::take_over(dir, &path, Some(&held)) {
                        return Err(refuse(&held, &format!("{why}, but {e:#}")));
                    }
                }
            }
        }
        bail!(
            "{}: cannot lock the results folder: its lock {} keeps changing (several writers starting at once?); nothing was written",
            dir.display(),
            path.display()
        )
    }

    /// Removes the lock of a dead holder (`held`; None: an unreadable lock) unless it changed.
    fn take_over(dir: &Path, path: &Path, held: Option<&Holder>) -> Result<()> {
        let tpath = dir.join(format!("{LOCK_FILE}.takeover"));
        let taking = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tpath);
        if let Err(e) = taking {
            if e.kind() != std::io::ErrorKind::AlreadyExists {
                bail!("cannot create {}: {e}", tpath.display());
            }
            // a contender killed during its takeover leaves the file behind
            if age(dir, &tpath).is_ok_and(|a| a > STALE_AFTER) {
                let _ = std::fs::remove_file(&tpath);
            }
            bail!("another process is taking the lock over");
        }
        let _guard = Takeover(tpath);
        let now = read_holder(path).ok().flatten();
        if now.as_ref().map(|h| &h.token) == held.map(|h| &h.token) {
            match std::fs::remove_file(path) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => bail!("cannot remove {}: {e}", path.display()),
            }
        }
        Ok(())
    }

    fn hold(path: PathBuf, token: String, period: Duration) -> FolderLock {
        let lost = Arc::new(AtomicBool::new(false));
        let (tx, rx) = mpsc::channel::<()>();
        let (p, t, l) = (path.clone(), token.clone(), lost.clone());
        let heartbeat = std::thread::Builder::new()
            .name("sweep-lock".into())
            .spawn(move || {
                while let Err(mpsc::RecvTimeoutError::Timeout) = rx.recv_timeout(period) {
                    if !beat(&p, &t) {
                        l.store(true, Ordering::Relaxed);
                        eprintln!(
                            "error: {}: this process no longer holds the lock of its results folder (removed or taken over): it stops writing",
                            p.display()
                        );
                        return;
                    }
                }
            })
            .ok();
        FolderLock {
            path,
            token,
            lost,
            stop: Some(tx),
            heartbeat,
        }
    }

    /// Whether the lock was lost (removed or taken over by another writer) since it was taken.
    pub fn lost(&self) -> bool {
        self.lost.load(Ordering::Relaxed)
    }
}

/// One heartbeat: the lock still carries `token`, so it is rewritten in place (same bytes, which
/// moves its modification time on the file server's clock). False: the lock is no longer ours.
fn beat(path: &Path, token: &str) -> bool {
    let Ok(text) = std::fs::read(path) else {
        return false;
    };
    let ours = serde_json::from_slice::<Holder>(&text).is_ok_and(|h| h.token == token);
    if ours {
        if let Ok(mut f) = std::fs::OpenOptions::new().write(true).open(path) {
            let _ = f.write_all(&text);
        }
    }
    ours
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(h) = self.heartbeat.take() {
            let _ = h.join();
        }
        let ours = read_holder(&self.path)
            .ok()
            .flatten()
            .is_some_and(|h| h.token == self.token);
        if ours {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}
