//! File sets: several files of one stage that belong together (`table.npy`, `table_stderr.npy`, `table.json`),
//! replaced as one so that a reader never mixes two runs and a killed writer never loses the previous set.
//!
//! **How.** The new files are staged in a folder `.staging-SET` inside the output folder (same filesystem), each
//! written and synced; then a marker `READY` is written atomically into it, listing the files. From that moment
//! the staged set is the current one: [`current_set_dir`] sends readers to the staging folder while it holds a
//! `READY`. The files are then committed one by one (a hard link, or a copy where links are not available, to a
//! temporary beside the target, renamed over it) and the staging folder is removed. So at every instant one
//! complete set is readable:
//!
//! - killed while staging (before `READY`): the top-level files are the previous set, untouched; the incomplete
//!   staging folder is removed by the next write of the set;
//! - killed after `READY`: the staging folder is the new set; the next write of the set finishes the commit
//!   (roll forward) before it starts its own.
//!
//! Stale temporaries of the older one-file-at-a-time writes (`.NAME.PID.tmp`) are removed by the next write too.
//!
//! **One writer at a time.** A write holds an exclusive advisory lock (`flock`) on `.lock-SET` in the folder from
//! its recovery step to its end, and removes the file when it is done. A second writer of the same set fails at
//! once with [`ArtifactError::Busy`] instead of deleting the first one's staging folder. A writer that dies
//! releases the lock with its process (the kernel drops it); the file it leaves is taken over and removed by the
//! next write.

use std::path::{Path, PathBuf};

use crate::io::{ArtifactError, write_atomic};

/// Prefix of the staging folder of a set.
pub const STAGING_PREFIX: &str = ".staging-";
/// The marker that makes a staged set complete; it lists the set's file names, one per line.
pub const READY: &str = "READY";
/// Prefix of the lock file that one writer of a set holds.
pub const LOCK_PREFIX: &str = ".lock-";
/// Attempts at taking the lock when the file is removed under us by the writer that held it.
const LOCK_ATTEMPTS: usize = 16;

/// A point of [`write_set_with`] at which a test can stop the writer, as a kill would.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetStep {
    /// File `i` of the set is staged.
    Staged(usize),
    /// The `READY` marker is written.
    Ready,
    /// File `i` is in place at the top level.
    Committed(usize),
    /// The staging folder is gone.
    Done,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ArtifactError + '_ {
    move |source| ArtifactError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The staging folder of set `set` in `dir`.
pub fn staging_dir(dir: &Path, set: &str) -> PathBuf {
    dir.join(format!("{STAGING_PREFIX}{set}"))
}

/// Where the current files of a set are: the staging folder while it holds a complete staged set (a write was
/// stopped after `READY`), `dir` otherwise.
pub fn current_set_dir(dir: &Path, set: &str) -> PathBuf {
    let staging = staging_dir(dir, set);
    if is_complete(&staging) {
        staging
    } else {
        dir.to_path_buf()
    }
}

/// Whether a staging folder holds `READY` and every file it lists (the writer never removes a staged file
/// before the whole folder; one missing means someone else did, and the set cannot be committed).
fn is_complete(staging: &Path) -> bool {
    match std::fs::read_to_string(staging.join(READY)) {
        Ok(list) => list
            .lines()
            .filter(|l| !l.is_empty())
            .all(|n| plain_name(n) && staging.join(n).is_file()),
        Err(_) => false,
    }
}

/// A file name that stays in its folder (what a set's names must be, in a `READY` list too).
fn plain_name(name: &str) -> bool {
    !(name.is_empty() || name == "." || name == ".." || name.contains(['/', '\\', '\n', '\0']))
}

/// Whether `path` still names the file `file` has open (it was not removed and recreated since).
#[cfg(unix)]
fn still_at(file: &std::fs::File, path: &Path) -> Result<bool, ArtifactError> {
    use std::os::unix::fs::MetadataExt;
    let held = file.metadata().map_err(io_err(path))?;
    Ok(std::fs::metadata(path).is_ok_and(|now| now.ino() == held.ino() && now.dev() == held.dev()))
}

/// Without inode numbers the check is skipped (a lock taken on a just-removed file is then possible).
#[cfg(not(unix))]
fn still_at(_file: &std::fs::File, _path: &Path) -> Result<bool, ArtifactError> {
    Ok(true)
}

/// The current version of `file`, a member of set `set` in its folder (see [`current_set_dir`]).
pub fn resolve(file: &Path, set: &str) -> PathBuf {
    match (file.parent(), file.file_name()) {
        (Some(parent), Some(name)) => {
            let dir = if parent.as_os_str().is_empty() {
                Path::new(".")
            } else {
                parent
            };
            let current = current_set_dir(dir, set);
            if current == dir {
                file.to_path_buf()
            } else {
                current.join(name)
            }
        }
        _ => file.to_path_buf(),
    }
}

/// Write `files` (name, bytes) into `dir` as one set (see the module docs).
pub fn write_set(dir: &Path, set: &str, files: &[(&str, &[u8])]) -> Result<(), ArtifactError> {
    write_set_with(dir, set, files, &mut |_| true)
}

/// [`write_set`], calling `proceed` after every step; when it returns false the writer stops there, leaving the
/// folder as a kill at that point would (for the kill-at-every-step tests).
pub fn write_set_with(
    dir: &Path,
    set: &str,
    files: &[(&str, &[u8])],
    proceed: &mut dyn FnMut(SetStep) -> bool,
) -> Result<(), ArtifactError> {
    for (name, _) in files {
        if !plain_name(name) || *name == READY {
            return Err(ArtifactError::invalid(
                &dir.join(name),
                "not a plain file name for a set",
            ));
        }
    }
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let lock = lock_set(dir, set)?;
    recover_set(dir, set)?;
    let staging = staging_dir(dir, set);
    std::fs::create_dir(&staging).map_err(io_err(&staging))?;
    for (i, (name, bytes)) in files.iter().enumerate() {
        let path = staging.join(name);
        let write = || -> std::io::Result<()> {
            use std::io::Write;
            let mut file = std::fs::File::create(&path)?;
            file.write_all(bytes)?;
            file.sync_all()
        };
        write().map_err(io_err(&path))?;
        if !proceed(SetStep::Staged(i)) {
            return Ok(());
        }
    }
    let list: String = files.iter().map(|(n, _)| format!("{n}\n")).collect();
    write_atomic(&staging.join(READY), list.as_bytes())?;
    if !proceed(SetStep::Ready) {
        return Ok(());
    }
    commit(dir, &staging, &mut |i| proceed(SetStep::Committed(i)))?;
    lock.release();
    let _ = proceed(SetStep::Done);
    Ok(())
}

/// The lock one writer of set `set` in `dir` holds (module docs); dropped without [`SetLock::release`] (an
/// error, or a stop that stands for a kill) it leaves its file for the next writer to take over.
#[derive(Debug)]
pub struct SetLock {
    path: PathBuf,
    file: std::fs::File,
}

impl SetLock {
    /// Remove the lock file while still holding the lock, then let it go.
    pub fn release(self) {
        let _ = std::fs::remove_file(&self.path);
        drop(self.file);
    }
}

/// Take the exclusive lock of set `set` in `dir`, or fail with [`ArtifactError::Busy`] if another writer holds
/// it. The file may be removed by the writer that held it between our open and our lock: then the lock is on a
/// file nobody else will open, and we try again on the path's new file.
pub fn lock_set(dir: &Path, set: &str) -> Result<SetLock, ArtifactError> {
    let path = dir.join(format!("{LOCK_PREFIX}{set}"));
    for _ in 0..LOCK_ATTEMPTS {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(io_err(&path))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(ArtifactError::Busy { path });
            }
            Err(std::fs::TryLockError::Error(source)) => {
                return Err(ArtifactError::Io { path, source });
            }
        }
        if still_at(&file, &path)? {
            return Ok(SetLock { path, file });
        }
    }
    Err(ArtifactError::Busy { path })
}

/// Finish or discard what an interrupted write of set `set` left in `dir`: a staged set with `READY` is
/// committed, one without is removed, and stale temporaries of the set's files are deleted.
pub fn recover_set(dir: &Path, set: &str) -> Result<(), ArtifactError> {
    let staging = staging_dir(dir, set);
    if is_complete(&staging) {
        commit(dir, &staging, &mut |_| true)?;
    } else if staging.exists() {
        std::fs::remove_dir_all(&staging).map_err(io_err(&staging))?;
    }
    Ok(())
}

/// Move a complete staged set into `dir`, file by file, then remove the staging folder. Each file is hard-linked
/// (or copied) to a temporary beside its target and renamed over it, so the staged copy stays whole until the
/// folder goes.
fn commit(
    dir: &Path,
    staging: &Path,
    proceed: &mut dyn FnMut(usize) -> bool,
) -> Result<(), ArtifactError> {
    let ready = staging.join(READY);
    let list = std::fs::read_to_string(&ready).map_err(io_err(&ready))?;
    let names: Vec<&str> = list.lines().filter(|l| !l.is_empty()).collect();
    for (i, name) in names.iter().enumerate() {
        let from = staging.join(name);
        let to = dir.join(name);
        let tmp = dir.join(format!(".{name}.commit.tmp"));
        let _ = std::fs::remove_file(&tmp);
        if std::fs::hard_link(&from, &tmp).is_err() {
            std::fs::copy(&from, &tmp).map_err(io_err(&tmp))?;
        }
        std::fs::rename(&tmp, &to).map_err(io_err(&to))?;
        if !proceed(i) {
            return Ok(());
        }
    }
    // Make the renames durable before the staged copies go.
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    std::fs::remove_dir_all(staging).map_err(io_err(staging))?;
    remove_stale_temporaries(dir, &names);
    Ok(())
}

/// Delete `.NAME.*.tmp` beside each of `names`: what a killed [`write_atomic`] of an earlier version left.
fn remove_stale_temporaries(dir: &Path, names: &[&str]) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().to_string();
        if names
            .iter()
            .any(|n| file.starts_with(&format!(".{n}.")) && file.ends_with(".tmp"))
        {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("msnet-set-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    /// The files of the set as a reader finds them.
    fn read(dir: &Path) -> Vec<Vec<u8>> {
        let at = current_set_dir(dir, "t");
        ["a", "b", "c"]
            .iter()
            .map(|n| std::fs::read(at.join(n)).unwrap_or_default())
            .collect()
    }

    #[test]
    fn a_kill_at_any_step_leaves_one_whole_set_and_the_next_write_cleans_up() {
        let old: Vec<&[u8]> = vec![b"old-a", b"old-b", b"old-c"];
        let new: Vec<&[u8]> = vec![b"new-a", b"new-b", b"new-c"];
        let steps = [
            SetStep::Staged(0),
            SetStep::Staged(1),
            SetStep::Staged(2),
            SetStep::Ready,
            SetStep::Committed(0),
            SetStep::Committed(1),
            SetStep::Committed(2),
            SetStep::Done,
        ];
        for stop in steps {
            let dir = temp("kill");
            let set = |v: &[&'static [u8]]| -> Vec<(&'static str, &'static [u8])> {
                vec![("a", v[0]), ("b", v[1]), ("c", v[2])]
            };
            write_set(&dir, "t", &set(&old)).unwrap();
            // A stale temporary of the one-file writer.
            std::fs::write(dir.join(".a.1234.tmp"), b"x").unwrap();
            write_set_with(&dir, "t", &set(&new), &mut |s| s != stop).unwrap();
            let seen = read(&dir);
            let old_set: Vec<Vec<u8>> = old.iter().map(|b| b.to_vec()).collect();
            let new_set: Vec<Vec<u8>> = new.iter().map(|b| b.to_vec()).collect();
            let before_ready = matches!(stop, SetStep::Staged(_));
            assert_eq!(
                seen,
                if before_ready {
                    old_set
                } else {
                    new_set.clone()
                },
                "stopped at {stop:?}"
            );
            // The next write recovers, then writes; nothing temporary is left.
            write_set(&dir, "t", &set(&new)).unwrap();
            assert_eq!(read(&dir), new_set);
            let mut left: Vec<String> = std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
                .collect();
            left.sort();
            assert_eq!(left, ["a", "b", "c"], "stopped at {stop:?}");
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }

    #[test]
    fn a_second_writer_is_refused_while_the_first_holds_the_lock_and_a_dead_ones_lock_is_taken_over()
     {
        let dir = temp("lock");
        write_set(&dir, "t", &[("a", b"1")]).unwrap();
        // A writer in the middle of its write (another open file description: flock treats it as another
        // process).
        let held = lock_set(&dir, "t").unwrap();
        match write_set(&dir, "t", &[("a", b"2")]) {
            Err(ArtifactError::Busy { path }) => assert!(path.ends_with(".lock-t")),
            other => panic!("expected Busy, got {other:?}"),
        }
        assert_eq!(std::fs::read(dir.join("a")).unwrap(), b"1");
        // Another set in the same folder is not blocked.
        write_set(&dir, "u", &[("b", b"1")]).unwrap();
        // The holder dies without removing its file (drop = the kernel releasing a dead process's lock).
        drop(held);
        assert!(dir.join(".lock-t").exists());
        write_set(&dir, "t", &[("a", b"3")]).unwrap();
        assert_eq!(std::fs::read(dir.join("a")).unwrap(), b"3");
        let mut left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        left.sort();
        assert_eq!(left, ["a", "b"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_staged_set_missing_a_file_is_discarded_not_committed() {
        let dir = temp("incomplete");
        write_set(&dir, "t", &[("a", b"old-a"), ("b", b"old-b")]).unwrap();
        write_set_with(&dir, "t", &[("a", b"new-a"), ("b", b"new-b")], &mut |s| {
            s != SetStep::Ready
        })
        .unwrap();
        std::fs::remove_file(staging_dir(&dir, "t").join("b")).unwrap();
        assert_eq!(current_set_dir(&dir, "t"), dir);
        write_set(&dir, "t", &[("a", b"3"), ("b", b"3")]).unwrap();
        assert_eq!(std::fs::read(dir.join("b")).unwrap(), b"3");
        assert!(!staging_dir(&dir, "t").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn refuses_names_that_leave_the_folder() {
        let dir = temp("names");
        assert!(write_set(&dir, "t", &[("../x", b"1")]).is_err());
        assert!(write_set(&dir, "t", &[("..", b"1")]).is_err());
        assert!(write_set(&dir, "t", &[(READY, b"1")]).is_err());
        // A READY list edited to reach outside the folder is not a complete set: discarded, never committed.
        write_set_with(&dir, "t", &[("a", b"1")], &mut |s| s != SetStep::Ready).unwrap();
        let escape = format!("../msnet-set-escape-{}", std::process::id());
        // staging/../NAME is dir/NAME, which exists; committing it would write dir/../NAME, outside.
        std::fs::write(dir.join(&escape[3..]), b"x").unwrap();
        std::fs::write(staging_dir(&dir, "t").join(READY), format!("a\n{escape}\n")).unwrap();
        assert_eq!(current_set_dir(&dir, "t"), dir);
        write_set(&dir, "t", &[("a", b"2")]).unwrap();
        assert!(!dir.join(&escape).exists());
        assert_eq!(std::fs::read(dir.join("a")).unwrap(), b"2");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
