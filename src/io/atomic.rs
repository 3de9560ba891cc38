//! Output files that appear whole or not at all.
//!
//! Results are written to a temporary file in the destination folder and renamed over the
//! final name only when complete, so an interrupted run never leaves a half file behind.

use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// A buffered writer to `<dir>/.<name>.tmp…` that becomes `path` on [`AtomicFile::commit`].
/// Dropped without commit, the temporary file is removed.
pub struct AtomicFile {
    path: PathBuf,
    writer: Option<BufWriter<tempfile::NamedTempFile>>,
}

impl AtomicFile {
    pub fn create(path: impl AsRef<Path>) -> io::Result<Self> {
        let path = path.as_ref().to_path_buf();
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&dir)?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = tempfile::Builder::new()
            .prefix(&format!(".{name}."))
            .suffix(".tmp")
            .tempfile_in(&dir)?;
        Ok(AtomicFile {
            path,
            writer: Some(BufWriter::with_capacity(1 << 20, tmp)),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes and renames the temporary file onto the final path (atomic against an
    /// interrupted or failed run; not a durability guarantee against power loss).
    pub fn commit(mut self) -> io::Result<()> {
        let w = self.writer.take().expect("AtomicFile committed twice");
        let tmp = w.into_inner().map_err(|e| e.into_error())?;
        // No fsync: the rename is what makes the file appear whole to anyone who looks, and an
        // fsync of a 100 MB particle table would cost more than the analysis that made it.
        // tempfile creates 0600; results are ordinary files.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            tmp.as_file()
                .set_permissions(fs::Permissions::from_mode(0o644))?;
        }
        tmp.persist(&self.path).map_err(|e| e.error)?;
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer.as_mut().expect("write after commit").write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.writer.as_mut().expect("flush after commit").flush()
    }
}

/// Whether `name` is one of [`AtomicFile`]'s temporary names: `.<final name>.<random>.tmp`,
/// the random part being six or more letters and digits (tempfile's default).
fn is_own_temporary(name: &str) -> bool {
    let Some(stem) = name.strip_prefix('.').and_then(|n| n.strip_suffix(".tmp")) else {
        return false;
    };
    match stem.rsplit_once('.') {
        Some((final_name, random)) => {
            !final_name.is_empty()
                && random.len() >= 6
                && random.bytes().all(|c| c.is_ascii_alphanumeric())
        }
        None => false,
    }
}

/// The lock file that marks an output folder as in use.
pub const LOCK_FILE: &str = ".granpack.lock";

/// A claim on an output folder for as long as it lives: while it does, a second granpack
/// asked to write there refuses, naming the holder, instead of sweeping this one's temporary
/// files away under it. Dropped, it removes its lock file. A process that claims a folder it
/// holds already (a study writing a run's folder inside its own) gets a claim that removes
/// nothing.
#[must_use = "the folder is claimed only while the lock lives"]
#[derive(Debug)]
pub struct OutputLock {
    path: Option<PathBuf>,
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        if let Some(p) = self.path.take() {
            let _ = fs::remove_file(p);
        }
    }
}

/// This process as a lock file names it: `pid start-time` (start time in clock ticks since
/// boot on Linux, so that a reused pid is not taken for the holder), then the command line.
fn lock_text() -> String {
    let args: Vec<String> = std::env::args().collect();
    format!(
        "{} {}\n{}\n",
        std::process::id(),
        start_time(std::process::id()).unwrap_or_default(),
        args.join(" ")
    )
}

/// Field 22 of /proc/PID/stat (the process' start time), or None where there is no /proc.
fn start_time(pid: u32) -> Option<u64> {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let after = &stat[stat.rfind(')')? + 1..];
    after.split_whitespace().nth(19)?.parse().ok()
}

/// Whether the process a lock file names still runs. Without /proc (not Linux) a lock is
/// taken as live: the message then says how to remove it.
fn holder_alive(pid: u32, started: Option<u64>) -> bool {
    if !Path::new("/proc/self/stat").exists() {
        return true;
    }
    match start_time(pid) {
        None => false,
        Some(now) => started.is_none_or(|s| s == now),
    }
}

/// Claims `dir` with [`LOCK_FILE`]: a live other holder is an error naming it; a lock left by
/// a process that no longer runs (killed) is taken over.
fn claim(dir: &Path) -> anyhow::Result<OutputLock> {
    let path = dir.join(LOCK_FILE);
    for _ in 0..2 {
        match fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(mut f) => {
                f.write_all(lock_text().as_bytes())?;
                return Ok(OutputLock { path: Some(path) });
            }
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
                let text = fs::read_to_string(&path).unwrap_or_default();
                let mut first = text.lines().next().unwrap_or("").split_whitespace();
                let pid: Option<u32> = first.next().and_then(|p| p.parse().ok());
                let started: Option<u64> = first.next().and_then(|t| t.parse().ok());
                let command = text.lines().nth(1).unwrap_or("").trim();
                match pid {
                    Some(p) if p == std::process::id() => return Ok(OutputLock { path: None }),
                    Some(p) if holder_alive(p, started) => anyhow::bail!(
                        "{} is in use by another granpack (pid {p}: `{command}`): two runs cannot write into one output folder; wait for it to finish or give another folder (if no granpack runs, remove {})",
                        dir.display(),
                        path.display()
                    ),
                    // Its holder was killed: the lock is stale.
                    _ => {
                        let _ = fs::remove_file(&path);
                    }
                }
            }
            Err(e) => {
                return Err(anyhow::anyhow!(
                    "cannot create the lock file {}: {e}",
                    path.display()
                ))
            }
        }
    }
    anyhow::bail!(
        "{} was claimed by another granpack while this one took over its stale lock; try again",
        dir.display()
    )
}

/// Makes `dir` ready to receive results and claims it: refuses a path that is a file (not a
/// folder) and a folder another live granpack writes into, creates it, and removes temporary
/// files of [`AtomicFile`]'s naming that a killed earlier run left (a kill between create and
/// rename cannot run any cleanup). Only the folder itself is swept, not its subfolders, and
/// only by the claim's first holder (the temporaries of a live run are its own). The claim
/// lasts as long as the returned lock.
pub fn prepare_output_dir(dir: &Path) -> anyhow::Result<OutputLock> {
    use anyhow::Context;
    if dir.exists() && !dir.is_dir() {
        anyhow::bail!(
            "output path {} is a file, not a folder: give a folder for the results",
            dir.display()
        );
    }
    fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the output folder {}", dir.display()))?;
    let lock = claim(dir)?;
    if lock.path.is_none() {
        return Ok(lock);
    }
    let entries = fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))?;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let is_file = entry.file_type().map(|t| t.is_file()).unwrap_or(false);
        if is_file && name.to_str().is_some_and(is_own_temporary) {
            fs::remove_file(entry.path()).with_context(|| {
                format!(
                    "cannot remove the stale temporary file {}",
                    entry.path().display()
                )
            })?;
        }
    }
    Ok(lock)
}

/// Writes a whole text file atomically, naming the file in any error.
pub fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    use anyhow::Context;
    let mut f = AtomicFile::create(path).with_context(|| format!("creating {}", path.display()))?;
    f.write_all(text.as_bytes())
        .and_then(|_| f.commit())
        .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_temporaries_of_our_naming_are_removed_and_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let keep = [
            "metrics.csv",
            ".hidden",
            ".notes.tmp",
            "x.ab12CD.tmp",
            ".a.b!c#d$.tmp",
        ];
        let stale = [".metrics.csv.ab12CD.tmp", ".phi_0.8.dump.Zz09aaQ.tmp"];
        for n in keep.iter().chain(&stale) {
            fs::write(dir.path().join(n), "x").unwrap();
        }
        let tmp = AtomicFile::create(dir.path().join("summary.json")).unwrap();
        drop(tmp);
        // A kill leaves the temporary behind; `forget` stands in for it.
        let live = AtomicFile::create(dir.path().join("rdf.csv")).unwrap();
        std::mem::forget(live);
        // The lock is released at once: the folder is listed as the run left it.
        drop(prepare_output_dir(dir.path()).unwrap());
        let mut left: Vec<String> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        left.sort();
        let mut want: Vec<String> = keep.iter().map(|s| s.to_string()).collect();
        want.sort();
        assert_eq!(left, want);
    }

    #[test]
    fn an_output_path_that_is_a_file_is_named_as_such() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("afile");
        fs::write(&f, "x").unwrap();
        let e = prepare_output_dir(&f).unwrap_err().to_string();
        assert!(
            e.contains("is a file, not a folder") && e.contains("afile"),
            "{e}"
        );
    }

    #[test]
    fn uncommitted_file_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.csv");
        {
            let mut f = AtomicFile::create(&p).unwrap();
            f.write_all(b"half").unwrap();
        }
        assert!(!p.exists());
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"whole").unwrap();
        f.commit().unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "whole");
    }

    #[test]
    fn a_folder_is_claimed_once_and_a_dead_holder_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let lock = prepare_output_dir(dir.path()).unwrap();
        let text = fs::read_to_string(dir.path().join(LOCK_FILE)).unwrap();
        assert!(
            text.starts_with(&format!("{} ", std::process::id())),
            "{text}"
        );
        // The same process claims it again (a run folder inside a study's): nothing removed.
        drop(prepare_output_dir(dir.path()).unwrap());
        assert!(dir.path().join(LOCK_FILE).exists());
        drop(lock);
        assert!(
            !dir.path().join(LOCK_FILE).exists(),
            "the claim ends with its lock"
        );
        // A lock whose process no longer runs (pid 0 never names a user process) is stale.
        fs::write(
            dir.path().join(LOCK_FILE),
            "0 1\ngranpack analyse x --out y\n",
        )
        .unwrap();
        let taken = prepare_output_dir(dir.path()).unwrap();
        drop(taken);
        // A live other holder (pid 1, init, always runs) is refused by name.
        if Path::new("/proc/1/stat").exists() {
            fs::write(dir.path().join(LOCK_FILE), "1\ngranpack run --out y\n").unwrap();
            let e = prepare_output_dir(dir.path()).unwrap_err().to_string();
            assert!(
                e.contains("in use by another granpack (pid 1: `granpack run --out y`)"),
                "{e}"
            );
        }
    }
}
