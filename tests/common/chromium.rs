//! A page opened in headless Chromium (Debian's `chromium`) for the page tests
//! (`tests/replay.rs`, `tests/report.rs`): its screenshot and its DOM, or the reason it could
//! not be opened here (the callers print it as a skip).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How long one Chromium call may take.
const LIMIT: Duration = Duration::from_secs(90);

/// What headless Chromium showed of a page.
pub struct Shown {
    /// The screenshot, decoded (its size is the window's: checked).
    pub shot: image::RgbImage,
    /// The DOM after the page's scripts ran, or why there is none.
    pub dom: Result<String, String>,
}

/// Opens `url` in headless Chromium with a `window` (width, height) twice, for a screenshot and
/// for the DOM, in a profile under `dir`. `Err` (a reason to skip) when there is no `chromium`
/// on PATH, it cannot start, does not finish within 90 s, or writes no screenshot.
pub fn open(url: &str, window: (u32, u32), dir: &Path) -> Result<Shown, String> {
    let exe = on_path().ok_or("no `chromium` binary on PATH")?;
    let shot = dir.join("shot.png");
    let profile = dir.join("chromium-profile");
    let command = |extra: &str| {
        let mut c = Command::new(&exe);
        c.args(["--headless", "--no-sandbox", "--disable-gpu"])
            .arg(format!("--window-size={},{}", window.0, window.1))
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(extra)
            .arg(url);
        c
    };
    let screenshot = format!("--screenshot={}", shot.display());
    run_with_timeout(&mut command(&screenshot), &dir.join("chromium-stdout.txt"))?;
    if !shot.is_file() {
        return Err("chromium ran but wrote no screenshot (it cannot start here)".into());
    }
    let img = image::open(&shot)
        .expect("the screenshot PNG decodes")
        .to_rgb8();
    assert_eq!((img.width(), img.height()), window, "the screenshot's size");
    println!("screenshot {}", shot.display());
    let dom_file = dir.join("dom.html");
    let dom = run_with_timeout(&mut command("--dump-dom"), &dom_file).and_then(|_| {
        let text = std::fs::read_to_string(&dom_file).unwrap_or_default();
        if text.trim().is_empty() {
            Err("chromium dumped no DOM".to_string())
        } else {
            Ok(text)
        }
    });
    Ok(Shown { shot: img, dom })
}

/// The page's `file://` address, with `fragment` (e.g. `#t=1.0`) appended.
pub fn file_url(page: &Path, fragment: &str) -> String {
    format!(
        "file://{}{fragment}",
        page.canonicalize().unwrap().display()
    )
}

/// Runs `cmd` with stdout to `stdout_file`, killed after [`LIMIT`]. `Err` when it cannot
/// start or does not finish in time.
fn run_with_timeout(cmd: &mut Command, stdout_file: &Path) -> Result<bool, String> {
    let f = std::fs::File::create(stdout_file).map_err(|e| e.to_string())?;
    let mut child = cmd
        .stdout(Stdio::from(f))
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot start chromium: {e}"))?;
    let start = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(st)) => return Ok(st.success()),
            Ok(None) if start.elapsed() > LIMIT => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!(
                    "chromium did not finish within {} s",
                    LIMIT.as_secs()
                ));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(100)),
            Err(e) => return Err(format!("waiting for chromium: {e}")),
        }
    }
}

fn on_path() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join("chromium"))
        .find(|p| p.is_file())
}
