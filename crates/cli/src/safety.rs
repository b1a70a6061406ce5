//! What keeps a user's files safe: one exit-code table for every command,
//! outputs that may not be one of the run's inputs, signal handling
//! (SIGINT, SIGTERM and SIGHUP alike), the hidden files to remove on an
//! exit that skips destructors, and an advisory lock beside an output.

use std::fmt;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::{Mutex, OnceLock};

use anyhow::Result;

/// Exit status: success.
pub const OK: u8 = 0;
/// Exit status: something the command judged failed (a criterion, a
/// `--fail-fast` variant, a `--only` row that differs, a bad scenario of
/// `check`), or an error while running.
pub const FAILED: u8 = 1;
/// Exit status: a usage error: a bad option, an invalid scenario, sweep
/// or programme file (or `--set`), an output that cannot be written
/// (a missing directory, not a regular file), is one of the inputs or
/// that another process is writing. Found before anything ran: nothing
/// was written.
pub const USAGE: u8 = 2;
/// Exit status: the runs finished but a result could not be written.
pub const NOT_WRITTEN: u8 = 3;

/// The exit-code table, as every command's `--help` prints it.
pub const EXIT_CODES: &str = "Exit status (every command): 0 success; 1 a failure the command \
judged (a criterion, a --fail-fast variant, a --only row that differs, a bad scenario of check) or \
an error while running (a log or table that cannot be read); 2 a usage error: a bad option, an \
invalid scenario, sweep or programme file or --set, an output that cannot be written (missing \
directory, not a regular file), is one of the inputs or that another process is writing (found \
before anything ran: nothing was written); 3 the runs finished but a result could not be written; \
130, 143, 129 stopped by SIGINT (Ctrl-C), SIGTERM, SIGHUP (128 + the signal; sweep and suite first \
finish the runs in progress, sweep writes the rows done).";

/// An error that carries its exit status (`main` exits with it).
#[derive(Debug)]
pub struct Coded {
    /// The exit status.
    pub code: u8,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for Coded {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Coded {}

/// A usage error (exit 2).
pub fn usage(message: impl fmt::Display) -> anyhow::Error {
    anyhow::Error::new(Coded {
        code: USAGE,
        message: message.to_string(),
    })
}

/// The exit status of an error: the first [`Coded`] in its chain, else 1.
pub fn code_of(e: &anyhow::Error) -> u8 {
    e.chain()
        .find_map(|c| c.downcast_ref::<Coded>())
        .map_or(FAILED, |c| c.code)
}

/// At most `max` characters of `text`, with the length said when cut.
pub fn cut(text: &str, max: usize) -> String {
    let n = text.chars().count();
    if n <= max {
        return text.to_owned();
    }
    let head: String = text.chars().take(max).collect();
    format!("{head}… ({n} characters)")
}

/// `message` with every `quoted` value cut to a readable length (an error
/// that echoes a 100000-character value prints its first 80 characters
/// and its length), and the whole cut at 4000 characters.
pub fn readable(message: &str) -> String {
    let mut out = String::with_capacity(message.len().min(4100));
    for (i, part) in message.split('`').enumerate() {
        if i > 0 {
            out.push('`');
        }
        if i % 2 == 1 {
            out.push_str(&cut(part, 80));
        } else {
            // Unquoted, a path or value can still be huge (a 100000-
            // character file name): cut each such word alone.
            for (j, word) in part.split(' ').enumerate() {
                if j > 0 {
                    out.push(' ');
                }
                if word.chars().count() > LONG_WORD {
                    out.push_str(&cut(word, 80));
                } else {
                    out.push_str(word);
                }
            }
        }
    }
    cut(&out, 4000)
}

/// An unquoted word of a message longer than this many characters is cut
/// by [`readable`] (a quoted value: beyond 80).
const LONG_WORD: usize = 200;

// --------------------------------------------------------------- progress

/// A plain progress line on stderr at a fixed interval when stderr is not
/// a terminal (a log file, a CI job), where the progress bar draws
/// nothing: `simulating: 42 % after 30 s`.
#[derive(Debug)]
pub struct PlainProgress {
    what: String,
    started: std::time::Instant,
    last: Mutex<std::time::Instant>,
    enabled: bool,
    interval: std::time::Duration,
}

impl PlainProgress {
    /// The interval between two lines (`ANTISLIP_PROGRESS_INTERVAL_S`, in
    /// seconds, changes it).
    pub const INTERVAL: std::time::Duration = std::time::Duration::from_secs(10);

    fn interval() -> std::time::Duration {
        std::env::var("ANTISLIP_PROGRESS_INTERVAL_S")
            .ok()
            .and_then(|v| v.parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s > 0.0)
            .map_or(Self::INTERVAL, std::time::Duration::from_secs_f64)
    }

    /// Lines prefixed with `what`, only when stderr is not a terminal.
    pub fn new(what: &str) -> Self {
        use std::io::IsTerminal as _;
        let now = std::time::Instant::now();
        Self {
            what: what.to_owned(),
            started: now,
            last: Mutex::new(now),
            enabled: !std::io::stderr().is_terminal(),
            interval: Self::interval(),
        }
    }

    /// Reports `done` (e.g. "42 of 168 runs", "42 %") if an interval has
    /// passed since the last line.
    pub fn tick(&self, done: impl FnOnce() -> String) {
        if !self.enabled {
            return;
        }
        let Ok(mut last) = self.last.lock() else {
            return;
        };
        if last.elapsed() < self.interval {
            return;
        }
        *last = std::time::Instant::now();
        let _ = writeln!(
            std::io::stderr(),
            "{}: {} after {} s",
            self.what,
            done(),
            self.started.elapsed().as_secs()
        );
    }
}

// ------------------------------------------------------------- identities

/// What a path is: its canonical form and, when it exists, its file
/// identity (device and inode on Unix).
#[derive(Debug, Clone, PartialEq, Eq)]
struct Identity {
    canonical: PathBuf,
    file: Option<(u64, u64)>,
}

fn identity(path: &Path) -> Option<Identity> {
    if let Ok(canonical) = fs::canonicalize(path) {
        let file = fs::metadata(&canonical).ok().map(|m| file_id(&m));
        return Some(Identity { canonical, file });
    }
    // Not there yet: its directory's canonical form and its name.
    let name = path.file_name()?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Some(Identity {
        canonical: fs::canonicalize(dir).ok()?.join(name),
        file: None,
    })
}

#[cfg(unix)]
fn file_id(m: &fs::Metadata) -> (u64, u64) {
    use std::os::unix::fs::MetadataExt;
    (m.dev(), m.ino())
}

#[cfg(not(unix))]
fn file_id(_: &fs::Metadata) -> (u64, u64) {
    (0, 0)
}

fn same(a: &Identity, b: &Identity) -> bool {
    a.canonical == b.canonical || (a.file.is_some() && a.file == b.file)
}

/// Refuses (exit 2) an output that is one of the inputs, or two outputs
/// that are one file: paths compared by their canonical form and by file
/// identity (device and inode: a hard link is the same file), never as
/// strings. `inputs` and `outputs` are (what it is, path), e.g.
/// ("the sweep file", …), ("-o", …). Call it before any work.
///
/// # Errors
/// A [`Coded`] usage error naming both.
pub fn refuse_clobbering(
    inputs: &[(String, PathBuf)],
    outputs: &[(String, PathBuf)],
) -> Result<()> {
    let ins: Vec<(&String, &PathBuf, Identity)> = inputs
        .iter()
        .filter_map(|(what, p)| {
            identity(p)
                .filter(|i| i.file.is_some())
                .map(|i| (what, p, i))
        })
        .collect();
    let outs: Vec<(&String, &PathBuf, Identity)> = outputs
        .iter()
        .filter_map(|(what, p)| identity(p).map(|i| (what, p, i)))
        .collect();
    for (i, (what, path, id)) in outs.iter().enumerate() {
        if let Some((input, ipath, _)) = ins.iter().find(|(_, _, x)| same(x, id)) {
            return Err(usage(format!(
                "{what} {} is {input} {}: writing it would destroy an input of this run (nothing was run; write the output elsewhere)",
                path.display(),
                ipath.display()
            )));
        }
        if let Some((other, opath, _)) = outs[..i].iter().find(|(_, _, x)| same(x, id)) {
            return Err(usage(format!(
                "{other} {} and {what} {} are one file: give each output its own name (nothing was run)",
                opath.display(),
                path.display()
            )));
        }
    }
    Ok(())
}

/// `(what, path)` pairs for [`refuse_clobbering`].
pub fn named(what: &str, path: impl Into<PathBuf>) -> (String, PathBuf) {
    (what.to_owned(), path.into())
}

// ---------------------------------------------------------------- signals

static SIGNAL: AtomicI32 = AtomicI32::new(0);
static GRACEFUL: AtomicBool = AtomicBool::new(false);
static GRACEFUL_MESSAGE: Mutex<String> = Mutex::new(String::new());
static INSTALLED: OnceLock<bool> = OnceLock::new();
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The name of a signal the command handles.
pub fn signal_name(signal: i32) -> &'static str {
    match signal {
        signal_hook::consts::SIGINT => "SIGINT",
        signal_hook::consts::SIGTERM => "SIGTERM",
        signal_hook::consts::SIGHUP => "SIGHUP",
        _ => "a signal",
    }
}

/// The exit status after `signal`: 128 + its number (130, 143, 129).
pub fn signal_exit(signal: i32) -> u8 {
    u8::try_from(128 + signal).unwrap_or(FAILED)
}

/// Handles SIGINT, SIGTERM and SIGHUP alike from now on. With `graceful`
/// (`Some(what happens)`), the first signal is only noted: the command
/// polls [`stop_requested`], finishes the work in progress and writes
/// what is done; a second signal quits at once. Without it, a signal
/// quits at once. Quitting removes every registered hidden file (see
/// [`register`]) and exits with 128 + the signal.
pub fn handle_signals(graceful: Option<&str>) {
    GRACEFUL.store(graceful.is_some(), Ordering::SeqCst);
    if let (Some(message), Ok(mut m)) = (graceful, GRACEFUL_MESSAGE.lock()) {
        message.clone_into(&mut m);
    }
    INSTALLED.get_or_init(|| {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
            return false;
        };
        std::thread::Builder::new()
            .name("signals".into())
            .spawn(move || {
                for signal in signals.forever() {
                    let first = SIGNAL
                        .compare_exchange(0, signal, Ordering::SeqCst, Ordering::SeqCst)
                        .is_ok();
                    if first && GRACEFUL.load(Ordering::SeqCst) {
                        let message = GRACEFUL_MESSAGE
                            .lock()
                            .map(|m| m.clone())
                            .unwrap_or_default();
                        let _ = writeln!(
                            std::io::stderr(),
                            "\n{}: stopping: {message} (send it again to quit now)",
                            signal_name(signal)
                        );
                        continue;
                    }
                    quit(signal);
                }
            })
            .is_ok()
    });
}

/// Removes the registered hidden files and exits with 128 + `signal`.
fn quit(signal: i32) -> ! {
    if let Ok(files) = PENDING.lock() {
        for f in files.iter() {
            let _ = fs::remove_file(f);
        }
    }
    let _ = writeln!(
        std::io::stderr(),
        "\n{}: stopped; nothing more was written",
        signal_name(signal)
    );
    std::process::exit(i32::from(signal_exit(signal)));
}

/// The signal that asked the command to stop, if one did.
pub fn stop_requested() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// A hidden file to remove if the process quits on a signal; removed from
/// the list when dropped.
#[derive(Debug)]
pub struct Registered(PathBuf);

/// Registers `path` (see [`Registered`]).
pub fn register(path: &Path) -> Registered {
    if let Ok(mut files) = PENDING.lock() {
        files.push(path.to_path_buf());
    }
    Registered(path.to_path_buf())
}

impl Drop for Registered {
    fn drop(&mut self) {
        if let Ok(mut files) = PENDING.lock()
            && let Some(i) = files.iter().position(|f| *f == self.0)
        {
            files.swap_remove(i);
        }
    }
}

// ------------------------------------------------------------------ locks

/// An advisory lock beside an output, `.NAME.lock` in its directory, held
/// (and the file holding this process's id) for as long as it lives;
/// removed when dropped. Another antislip writing the same output is
/// refused with the first one's process id.
#[derive(Debug)]
pub struct OutputLock {
    path: PathBuf,
    file: Option<fs::File>,
    _registered: Registered,
}

/// The lock file of `target`.
pub fn lock_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let dir = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    dir.join(format!(".{name}.lock"))
}

impl OutputLock {
    /// Takes the lock of `target`, then removes the stale hidden `.part`
    /// files of `target` (only its writer makes them, and it holds this
    /// lock: any there are left by a writer that was killed).
    ///
    /// # Errors
    /// A usage error (exit 2) when another process holds it, naming its
    /// process id; an I/O error when the lock file cannot be made.
    pub fn acquire(target: &Path) -> Result<Self> {
        Self::acquire_with(target, &mut |_, _| {})
    }

    /// [`OutputLock::acquire`], calling `between(attempt, lock_path)` after
    /// each attempt opened the lock file and before it locks it: where a
    /// previous holder may remove the file (the race the retry is for; the
    /// tests make it happen).
    fn acquire_with(target: &Path, between: &mut dyn FnMut(u32, &Path)) -> Result<Self> {
        let path = lock_path(target);
        let dir = path.parent().unwrap_or_else(|| Path::new("."));
        if !dir.is_dir() {
            return Err(usage(format!(
                "cannot write {}: the directory {} does not exist",
                target.display(),
                dir.display()
            )));
        }
        if let Ok(meta) = fs::symlink_metadata(target)
            && !meta.is_file()
        {
            return Err(usage(format!(
                "cannot write {}: it exists and is not a regular file (give a file name)",
                target.display()
            )));
        }
        for attempt in 0..8 {
            let file = fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(|e| {
                    anyhow::anyhow!(
                        "cannot create the lock file {} for {}: {}",
                        path.display(),
                        target.display(),
                        crate::safety::io_cause(&e)
                    )
                })?;
            between(attempt, &path);
            match file.try_lock() {
                Ok(()) => {}
                Err(fs::TryLockError::WouldBlock) => {
                    let pid = fs::read_to_string(&path).unwrap_or_default();
                    let pid = pid.trim();
                    return Err(usage(format!(
                        "{} is being written by another antislip (process {}; lock {}): wait for it to finish, or write elsewhere",
                        target.display(),
                        if pid.is_empty() { "unknown" } else { pid },
                        path.display()
                    )));
                }
                Err(fs::TryLockError::Error(e)) => {
                    return Err(anyhow::anyhow!(
                        "cannot lock {}: {}",
                        path.display(),
                        io_cause(&e)
                    ));
                }
            }
            // The holder before us may have removed the file after we
            // opened it: then ours is a lock on nothing. Try again.
            let ours = file.metadata().ok().map(|m| file_id(&m));
            let there = fs::metadata(&path).ok().map(|m| file_id(&m));
            if ours.is_none() || ours != there {
                continue;
            }
            let mut f = &file;
            let _ = f.set_len(0);
            let _ = write!(f, "{}", std::process::id());
            let _ = f.flush();
            let lock = Self {
                _registered: register(&path),
                path,
                file: Some(file),
            };
            remove_stale_parts(target);
            return Ok(lock);
        }
        anyhow::bail!(
            "cannot lock {}: the lock file keeps being replaced",
            path.display()
        )
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        // Removed while still held: a process waiting on the old file sees
        // it replaced and tries again.
        let _ = fs::remove_file(&self.path);
        drop(self.file.take());
    }
}

/// Removes `.NAME.*.part` beside `target`.
fn remove_stale_parts(target: &Path) {
    let Some(name) = target.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return;
    };
    let dir = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let prefix = format!(".{name}.");
    let Ok(entries) = fs::read_dir(&dir) else {
        return;
    };
    for e in entries.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        if n.starts_with(&prefix) && n.ends_with(".part") && n.len() > prefix.len() + 5 {
            let _ = fs::remove_file(e.path());
        }
    }
}

/// An I/O error in words, naming a full disk as such.
pub fn io_cause(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::StorageFull => {
            "no space left on the device (ENOSPC): free some space, or write elsewhere".into()
        }
        std::io::ErrorKind::QuotaExceeded => "the disk quota is exceeded".into(),
        _ => e.to_string(),
    }
}

/// Locks every output in `targets` (see [`OutputLock`]).
///
/// # Errors
/// As [`OutputLock::acquire`].
pub fn lock_all<'a>(targets: impl IntoIterator<Item = &'a Path>) -> Result<Vec<OutputLock>> {
    targets.into_iter().map(OutputLock::acquire).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hard_links_and_other_spellings_are_one_file() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.toml");
        fs::write(&a, "x").unwrap();
        let link = dir.path().join("b.toml");
        fs::hard_link(&a, &link).unwrap();
        let spelled = dir.path().join(".").join("a.toml");
        for out in [&a, &link, &spelled] {
            let e =
                refuse_clobbering(&[named("the scenario", &a)], &[named("-o", out)]).unwrap_err();
            assert_eq!(code_of(&e), USAGE);
            assert!(e.to_string().contains("destroy an input"), "{e}");
        }
        let other = dir.path().join("c.mcap");
        refuse_clobbering(&[named("the scenario", &a)], &[named("-o", &other)]).unwrap();
        let e = refuse_clobbering(
            &[],
            &[
                named("-o", &other),
                named("--csv", spelled.with_file_name("c.mcap")),
            ],
        )
        .unwrap_err();
        assert!(e.to_string().contains("are one file"), "{e}");
    }

    #[test]
    fn a_second_lock_is_refused_with_the_first_ones_pid() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("r.parquet");
        let stale = dir.path().join(".r.parquet.abc123.part");
        fs::write(&stale, "old").unwrap();
        let first = OutputLock::acquire(&target).unwrap();
        assert!(!stale.exists(), "the stale part file is removed");
        let e = OutputLock::acquire(&target).unwrap_err();
        assert_eq!(code_of(&e), USAGE);
        assert!(
            e.to_string()
                .contains(&format!("process {}", std::process::id())),
            "{e}"
        );
        drop(first);
        assert!(!lock_path(&target).exists());
        let again = OutputLock::acquire(&target).unwrap();
        drop(again);
    }

    /// The race the retry is for: the previous holder removes the lock
    /// file after we opened it and before we lock it (and a third writer
    /// makes a new one and locks it). A lock on the removed file would
    /// lock nothing: the third writer would hold the live one too. The
    /// retry opens the live file and is refused by its holder; once that
    /// one is gone it takes a lock on the file that is there.
    #[test]
    fn a_lock_file_replaced_while_locking_is_opened_again() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("r.parquet");
        let lock = lock_path(&target);
        let mut third: Option<OutputLock> = None;
        let mut attempts = Vec::new();
        let e = OutputLock::acquire_with(&target, &mut |attempt, path| {
            attempts.push(attempt);
            if attempt == 0 {
                fs::remove_file(path).unwrap();
                third = Some(OutputLock::acquire(&target).unwrap());
            }
        })
        .unwrap_err();
        assert_eq!(attempts, [0, 1], "opened again after the replacement");
        assert_eq!(code_of(&e), USAGE, "{e}");
        assert!(
            e.to_string()
                .contains(&format!("process {}", std::process::id())),
            "refused by the third writer, which holds the live file: {e}"
        );
        // The same race when nobody takes the lock meanwhile: the lock
        // taken is on the file at the lock's path.
        drop(third);
        let mut attempts = 0;
        let ours = OutputLock::acquire_with(&target, &mut |attempt, path| {
            attempts += 1;
            if attempt == 0 {
                fs::remove_file(path).unwrap();
                fs::write(path, "someone else's").unwrap();
            }
        })
        .unwrap();
        assert_eq!(attempts, 2);
        let held = ours.file.as_ref().unwrap().metadata().unwrap();
        let there = fs::metadata(&lock).unwrap();
        assert_eq!(file_id(&held), file_id(&there));
        assert_eq!(
            fs::read_to_string(&lock).unwrap(),
            std::process::id().to_string()
        );
    }

    #[test]
    fn quoted_values_are_cut_in_messages() {
        let long = "y".repeat(100_000);
        let m = readable(&format!(
            "f.toml:3:1: `set.x`: unknown variant `{long}`, expected `a`"
        ));
        assert!(
            m.starts_with("f.toml:3:1: `set.x`: unknown variant `yyyy"),
            "{m}"
        );
        assert!(m.contains("… (100000 characters)`, expected `a`"), "{m}");
        assert!(m.len() < 200, "{}", m.len());
        assert_eq!(readable("plain `k`"), "plain `k`");
        // Unquoted: a word beyond 200 characters is cut, shorter ones kept.
        let path = format!("{}.toml", "b".repeat(100_000));
        let m = readable(&format!(
            "f.toml:1:1: `base`: cannot read {path}: No such file"
        ));
        assert!(
            m.starts_with(&format!(
                "f.toml:1:1: `base`: cannot read {}",
                "b".repeat(80)
            )),
            "{m}"
        );
        assert!(m.contains("(100006 characters) No such file"), "{m}");
        assert!(m.len() < 200, "{}", m.len());
        let word = "w".repeat(200);
        assert_eq!(readable(&format!("a {word} b")), format!("a {word} b"));
    }

    #[test]
    fn long_values_are_cut() {
        assert_eq!(cut("abc", 3), "abc");
        let long = "x".repeat(100_260);
        let c = cut(&long, 80);
        assert!(c.starts_with(&"x".repeat(80)));
        assert!(c.ends_with("(100260 characters)"));
        assert!(c.chars().count() < 110);
    }
}
