//! What every subcommand shares: loading the robot, printing JSON, checking output
//! locations before the work, and stopping cleanly on Ctrl-C.

use flexslew::Robot;
use std::path::Path;
use std::sync::atomic::{AtomicI32, Ordering};

/// The robot from `--robot FILE`, or the embedded default.
pub fn load_robot(path: Option<&Path>) -> anyhow::Result<Robot> {
    match path {
        None => Ok(Robot::sandia()),
        Some(p) => {
            // The bounded reader; its reason said once, under this file's name.
            let text = flexslew::io::read_text(p).map_err(|e| {
                anyhow::anyhow!(
                    "cannot read robot file {}: {}",
                    p.display(),
                    os_message(&e.error)
                )
            })?;
            Ok(Robot::from_toml_str(&text, &p.display().to_string())?)
        }
    }
}

/// The program's command line as typed (arguments with spaces quoted).
pub fn command_line() -> String {
    std::env::args()
        .map(|a| match a.contains([' ', '"', '\'']) {
            true => format!("'{}'", a.replace('\'', "'\\''")),
            false => a,
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Print one JSON object on stdout.
pub fn print_json(value: &serde_json::Value) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string(value)?);
    Ok(())
}

/// An interrupted command (Ctrl-C or a termination signal): `main` prints it and exits
/// with 128 + the signal number (130 for Ctrl-C), as shells do.
#[derive(Debug)]
pub struct Interrupted {
    pub signal: i32,
    /// What happened to the output, e.g. "flexslew-out was left as it was".
    pub outcome: String,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "interrupted; {}", self.outcome)
    }
}

impl std::error::Error for Interrupted {}

/// The signal that interrupted the program since [`catch_interrupts`] (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);

#[cfg(unix)]
extern "C" fn on_signal(signal: libc::c_int) {
    // Only async-signal-safe work here: a flag and one write(2).
    SIGNAL.store(signal, Ordering::SeqCst);
    let msg = b"\ninterrupted: stopping at the next step (again to quit at once)\n";
    unsafe {
        libc::write(2, msg.as_ptr().cast(), msg.len());
    }
}

/// From now on Ctrl-C (SIGINT) and SIGTERM set a flag ([`interrupted`]) that the command's
/// progress callbacks check, so it stops at its next step and cleans up; a second signal
/// ends the program at once (the handler is reset after the first).
pub fn catch_interrupts() {
    #[cfg(unix)]
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        action.sa_flags = libc::SA_RESETHAND;
        libc::sigemptyset(&mut action.sa_mask);
        for signal in [libc::SIGINT, libc::SIGTERM] {
            libc::sigaction(signal, &action, std::ptr::null_mut());
        }
    }
}

/// The signal caught since [`catch_interrupts`], if any.
pub fn interrupted() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// After a command's writes, made with [`catch_interrupts`] installed (so a Ctrl-C during
/// them only sets the flag and the tmp+rename writers finish, leaving no temporary file):
/// a signal caught meanwhile becomes [`Interrupted`], `outcome` saying what was written.
pub fn check_interrupted(outcome: &str) -> anyhow::Result<()> {
    match interrupted() {
        Some(signal) => Err(Interrupted {
            signal,
            outcome: outcome.to_string(),
        }
        .into()),
        None => Ok(()),
    }
}

/// The nearest existing folder at or above `dir` (`.` for a relative path with none).
fn existing_ancestor(dir: &Path) -> Result<&Path, &Path> {
    for a in dir.ancestors() {
        let a = if a.as_os_str().is_empty() {
            Path::new(".")
        } else {
            a
        };
        if a.is_dir() {
            return Ok(a);
        }
        if a.exists() {
            return Err(a);
        }
    }
    Ok(Path::new("."))
}

/// Check, before any work, that output folder `dir` (of flag `flag`) can be written: it
/// is a folder or can be created, and files can be created in it. Nothing is created.
pub fn check_out_dir(dir: Option<&Path>, flag: &str) -> anyhow::Result<()> {
    match dir {
        Some(dir) => writable_folder(dir, &format!("{flag} {}", dir.display())),
        None => Ok(()),
    }
}

/// Check, before any work, that output file `file` (of flag `flag`) can be written: it is
/// not a folder, and its folder is writable or can be created. Nothing is created.
pub fn check_out_file(file: &Path, flag: &str) -> anyhow::Result<()> {
    let label = format!("{flag} {}", file.display());
    anyhow::ensure!(!file.is_dir(), "{label}: is a folder; give a file name");
    let parent = file.parent().filter(|p| !p.as_os_str().is_empty());
    writable_folder(parent.unwrap_or(Path::new(".")), &label)
}

fn writable_folder(dir: &Path, label: &str) -> anyhow::Result<()> {
    if dir.exists() && !dir.is_dir() {
        anyhow::bail!("{label}: {} exists and is not a folder", dir.display());
    }
    let base = existing_ancestor(dir).map_err(|file| {
        anyhow::anyhow!(
            "{label}: {} is a file, so the folder cannot be created",
            file.display()
        )
    })?;
    // An unnamed temporary file where the files (or the missing folders) would go.
    tempfile::tempfile_in(base).map_err(|e| {
        anyhow::anyhow!(
            "{label}: cannot write in {}: {}",
            base.display(),
            os_message(&e)
        )
    })?;
    Ok(())
}

/// An I/O error's message without the "(os error N)" suffix.
pub fn os_message(e: &std::io::Error) -> String {
    let s = e.to_string();
    match s.find(" (os error") {
        Some(i) => s[..i].to_string(),
        None => s,
    }
}
