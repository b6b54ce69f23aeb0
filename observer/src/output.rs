//! The one way this project writes a file: atomically, never through a link, never over an
//! input.
//!
//! [`write_atomic`] (and its streaming form [`write_atomic_with`]) writes into a temporary file
//! created by the `tempfile` crate in the target's directory (unpredictable name, `O_EXCL`, no
//! symlink following), syncs it, and renames it over the target. Readers never see a partial
//! file, and a planted symlink at a guessable temporary name cannot redirect the write.
//!
//! Refusals, each with a message that names the path:
//! - a target that exists and is not a regular file (a symlink, a device such as
//!   `/dev/stdout`, a FIFO, a directory): renaming over it would replace it; the path `-`
//!   means standard output instead;
//! - a read-only target (its mode would silently change);
//! - a target that is one of the command's inputs ([`ensure_not_input`]).
//!
//! Temporary files are named `.NAME.aerobat-XXXXXX.tmp`. Each one alive is registered, so that
//! an interrupt handler can delete them ([`remove_live_temporaries`]), and a write removes the
//! leftovers of an earlier, killed write of the same target before it starts.

use std::ffi::OsString;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Marker between the target's name and the random part of a temporary file's name.
const TEMP_MARK: &str = ".aerobat-";
/// Suffix of every temporary file.
const TEMP_SUFFIX: &str = ".tmp";

/// Temporary files being written right now, for [`remove_live_temporaries`].
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn invalid(path: &Path, why: &str) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("{}: {why}", path.display()),
    )
}

/// Whether `path` is the standard-output path `-`.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Deletes every temporary file that is being written (called from an interrupt handler, so
/// that Ctrl-C leaves no hidden files behind). Safe to call at any time.
pub fn remove_live_temporaries() {
    let live = match LIVE.lock() {
        Ok(l) => l.clone(),
        Err(poisoned) => poisoned.into_inner().clone(),
    };
    for p in live {
        let _ = std::fs::remove_file(p);
    }
}

fn register(p: &Path) {
    if let Ok(mut l) = LIVE.lock() {
        l.push(p.to_path_buf());
    }
}

fn unregister(p: &Path) {
    if let Ok(mut l) = LIVE.lock() {
        l.retain(|q| q != p);
    }
}

fn temp_prefix(name: &std::ffi::OsStr) -> OsString {
    let mut prefix = OsString::from(".");
    prefix.push(name);
    prefix.push(TEMP_MARK);
    prefix
}

/// Removes the temporary files an earlier, interrupted write of `name` left in `dir`, also
/// those of the writers this one replaced (`.NAME.tmp.PID.N`, `.NAME.tmp-PID`).
fn remove_stale(dir: &Path, name: &std::ffi::OsStr) {
    let prefix = temp_prefix(name);
    let prefix = prefix.to_string_lossy();
    let legacy = format!(".{}.tmp", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let live = LIVE.lock().map(|l| l.clone()).unwrap_or_default();
    for e in entries.flatten() {
        let n = e.file_name();
        let n = n.to_string_lossy();
        let path = e.path();
        let ours = n.starts_with(prefix.as_ref()) && n.ends_with(TEMP_SUFFIX);
        let old = n
            .strip_prefix(legacy.as_str())
            .is_some_and(|rest| rest.starts_with(['.', '-']));
        if (ours || old) && !live.contains(&path) && e.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(path);
        }
    }
}

/// Checks that `path` may be replaced: it does not exist, or it is a writable regular file.
pub fn check_target(path: &Path) -> io::Result<()> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io::Error::new(e.kind(), format!("{}: {e}", path.display()))),
        Ok(m) if m.file_type().is_symlink() => Err(invalid(
            path,
            "is a symbolic link; refusing to replace it (name the file it points to)",
        )),
        Ok(m) if !m.is_file() => Err(invalid(
            path,
            "exists and is not a regular file; refusing to replace it (use '-' for stdout)",
        )),
        Ok(m) if m.permissions().readonly() => Err(invalid(
            path,
            "is read-only; refusing to replace it (remove it or make it writable first)",
        )),
        Ok(_) => Ok(()),
    }
}

/// The identity of an existing file (device and inode on Unix, the canonical path elsewhere).
fn identity(path: &Path) -> Option<(u64, u64, PathBuf)> {
    let canonical = std::fs::canonicalize(path).ok()?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let m = std::fs::metadata(&canonical).ok()?;
        Some((m.dev(), m.ino(), canonical))
    }
    #[cfg(not(unix))]
    {
        Some((0, 0, canonical))
    }
}

/// Refuses an output that is one of the inputs, or resolves to the same file (through `..`,
/// symlinks or hard links). `-` (stdout) is never an input.
pub fn ensure_not_input(output: &Path, inputs: &[&Path]) -> io::Result<()> {
    if is_stdout(output) {
        return Ok(());
    }
    let out = identity(output);
    for input in inputs {
        let same = match (&out, identity(input)) {
            (Some(a), Some(b)) => (a.0, a.1) == (b.0, b.1) || a.2 == b.2,
            _ => false,
        };
        if same {
            return Err(invalid(
                output,
                &format!(
                    "is also an input ({}); refusing to overwrite it, choose another output",
                    input.display()
                ),
            ));
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically (see the module documentation); `-` is stdout.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Streams the content into `path` atomically: `fill` writes into a buffered temporary file,
/// which then replaces `path`. On any error, the temporary file is removed and `path` is
/// unchanged. `-` streams to stdout.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    if is_stdout(path) {
        let stdout = io::stdout();
        let mut lock = io::BufWriter::new(stdout.lock());
        fill(&mut lock)?;
        return lock.flush();
    }
    let name = path
        .file_name()
        .ok_or_else(|| invalid(path, "not a file path"))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    check_target(path)?;
    remove_stale(&dir, name);
    let tmp = tempfile::Builder::new()
        .prefix(&temp_prefix(name))
        .suffix(TEMP_SUFFIX)
        .tempfile_in(&dir)
        .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", dir.display())))?;
    let tmp_path = tmp.path().to_path_buf();
    register(&tmp_path);
    let result = (|| {
        let mut w = io::BufWriter::new(tmp.as_file());
        fill(&mut w)?;
        w.flush()?;
        drop(w);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // tempfile creates 0600; a result file is as readable as any other output.
            tmp.as_file()
                .set_permissions(std::fs::Permissions::from_mode(0o644))?;
        }
        tmp.as_file().sync_all()?;
        // Checked again just before the rename: the target may have changed meanwhile.
        check_target(path)?;
        tmp.persist(path).map(|_| ()).map_err(|e| e.error)
    })();
    unregister(&tmp_path);
    // On failure `tmp` (or the error's file) was dropped, which deleted it.
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> tempfile::TempDir {
        tempfile::Builder::new()
            .prefix(&format!("observer-output-{tag}"))
            .tempdir()
            .expect("tempdir")
    }

    #[test]
    fn writes_and_replaces_regular_files_only() {
        let d = dir("reg");
        let p = d.path().join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(
            std::fs::read_dir(d.path()).unwrap().count(),
            1,
            "no temp left"
        );
        let sub = d.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        assert!(write_atomic(&sub, b"x").is_err());
        assert!(sub.is_dir());
    }

    #[cfg(unix)]
    #[test]
    fn refuses_symlinks_read_only_files_and_inputs() {
        use std::os::unix::fs::PermissionsExt;
        let d = dir("refuse");
        let victim = d.path().join("victim.txt");
        std::fs::write(&victim, b"keep").unwrap();
        let link = d.path().join("link.txt");
        std::os::unix::fs::symlink(&victim, &link).unwrap();
        let e = write_atomic(&link, b"evil").unwrap_err();
        assert!(e.to_string().contains("symbolic link"), "{e}");
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );

        let ro = d.path().join("ro.txt");
        std::fs::write(&ro, b"ro").unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o444)).unwrap();
        let e = write_atomic(&ro, b"x").unwrap_err();
        assert!(e.to_string().contains("read-only"), "{e}");
        assert_eq!(std::fs::read(&ro).unwrap(), b"ro");

        let via_dots = d.path().join("sub/../victim.txt");
        std::fs::create_dir(d.path().join("sub")).unwrap();
        let e = ensure_not_input(&via_dots, &[&victim]).unwrap_err();
        assert!(e.to_string().contains("is also an input"), "{e}");
        assert!(
            ensure_not_input(&link, &[&victim]).is_err(),
            "a link to an input"
        );
        assert!(ensure_not_input(&d.path().join("new.txt"), &[&victim]).is_ok());
    }

    #[test]
    fn removes_stale_temporaries_of_the_same_target() {
        let d = dir("stale");
        let stale = d.path().join(".a.csv.aerobat-XYZ123.tmp");
        std::fs::write(&stale, b"left by a killed run").unwrap();
        let other = d.path().join(".b.csv.aerobat-XYZ123.tmp");
        std::fs::write(&other, b"another target's").unwrap();
        write_atomic(&d.path().join("a.csv"), b"t\n").unwrap();
        assert!(!stale.exists());
        assert!(other.exists());
    }

    #[test]
    fn failing_fill_leaves_target_and_no_temporary() {
        let d = dir("fail");
        let p = d.path().join("a.txt");
        std::fs::write(&p, b"old").unwrap();
        let r = write_atomic_with(&p, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }
}
