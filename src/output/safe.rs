//! Safe output files (issue 15, item 1): an output never replaces one of the command's inputs,
//! never writes through a symbolic link unless asked, and appears complete or not at all.
//!
//! Implements no equation; it only decides where bytes go. Every command that writes a file
//! (`run -o` and `--counts-json`, `impulse --csv/--plot`, `calibrate --csv/--plot`, `validate
//! --out`, and `sweep` / `merge` through the same helper) goes through [`PendingFile`]:
//!
//! 1. [`PendingFile::create`] checks the path before any work: its folder exists, it is not a
//!    folder, it is not a symbolic link (unless `follow_symlinks`), and it is none of the
//!    command's inputs or other outputs, compared as canonical paths (so `./a/../sc.toml`, a
//!    symbolic link to the scenario, and a hard link to it are all recognised). It then creates
//!    a temporary file `.NAME.dthsim-PID-K.partial` in the target's folder (which also proves
//!    the folder writable).
//! 2. The command writes into [`PendingFile::file`] (or into [`PendingFile::write_path`] for
//!    libraries that open the path themselves, such as the SVG backend).
//! 3. [`PendingFile::commit`] flushes it to disk and renames it onto the target in one step.
//!    A `PendingFile` dropped without `commit` (error, panic unwinding) removes its temporary
//!    file, so the target is either untouched or complete. After `SIGKILL` the temporary file
//!    stays (nothing can run); for MCAP files `dthsim recover` turns it into a valid file.
//!
//! Devices (`/dev/null`, `/dev/full`, a terminal) cannot be renamed onto: they are written
//! directly. FIFOs and sockets are refused (opening a FIFO without a reader blocks forever).
//!
//! [`default_output_name`] turns a scenario name into a safe file name for `out/`.

use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};

/// Why an output path is refused (bad input, exit code 2) or could not be written (exit 1).
#[derive(Debug, thiserror::Error)]
pub enum SafeError {
    /// The path is not acceptable as an output.
    #[error("invalid value for {flag}: {path}: {why}")]
    Refused {
        /// The flag that named the path (`-o`, `--csv`, ...).
        flag: String,
        /// The path as given.
        path: String,
        /// What is wrong and what is allowed.
        why: String,
    },
    /// Creating, writing or renaming the file failed at run time.
    #[error("{path}: cannot write {what}: {source}")]
    Io {
        /// The path as given.
        path: String,
        /// What was being written.
        what: String,
        /// The OS reason.
        #[source]
        source: io::Error,
    },
}

impl SafeError {
    /// 2 for a refused path (bad input), 1 for a failure while writing.
    pub fn exit_code(&self) -> i32 {
        match self {
            SafeError::Refused { .. } => 2,
            SafeError::Io { .. } => 1,
        }
    }
}

/// A file the command reads or already writes, that an output must not replace.
#[derive(Debug, Clone)]
pub struct Claimed {
    /// What it is, for the message ("the scenario file", "the -o output").
    pub what: String,
    /// Its path as given.
    pub path: PathBuf,
}

impl Claimed {
    /// A claimed path with its description.
    pub fn new(what: impl Into<String>, path: impl Into<PathBuf>) -> Self {
        Self {
            what: what.into(),
            path: path.into(),
        }
    }
}

/// How [`PendingFile::create`] checks a path.
#[derive(Debug, Clone, Default)]
pub struct OutputPolicy {
    /// Inputs and other outputs of the command: the output must be none of them.
    pub claimed: Vec<Claimed>,
    /// Write through a symbolic link at the output path (replacing the file it points to).
    pub follow_symlinks: bool,
}

/// The canonical form of a path that may not exist yet: its folder canonicalised, joined with
/// the file name. `None` when the folder does not exist.
fn canonical_target(path: &Path) -> Option<PathBuf> {
    if let Ok(c) = path.canonicalize() {
        return Some(c);
    }
    let name = path.file_name()?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Some(dir.canonicalize().ok()?.join(name))
}

/// `(device, inode)` of an existing file, following symbolic links.
fn file_id(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    let m = std::fs::metadata(path).ok()?;
    Some((m.dev(), m.ino()))
}

/// The one file being written: a temporary file beside the target, renamed onto it by
/// [`PendingFile::commit`] (see the module documentation).
#[derive(Debug)]
pub struct PendingFile {
    /// The path as given (for messages).
    shown: PathBuf,
    /// Where the finished file goes (the link's target when a symbolic link is followed).
    target: PathBuf,
    /// The canonical target, for comparisons with other outputs.
    canonical: PathBuf,
    /// The temporary file; `None` for a device written directly.
    temp: Option<PathBuf>,
    file: Option<File>,
    committed: bool,
}

impl PendingFile {
    /// Checks `path` as the output named by `flag` under `policy` and creates its temporary
    /// file. Refusals are [`SafeError::Refused`] (exit 2); a folder that refuses the temporary
    /// file is refused too (the command has not started).
    pub fn create(flag: &str, path: &Path, policy: &OutputPolicy) -> Result<Self, SafeError> {
        let refuse = |why: String| SafeError::Refused {
            flag: flag.to_string(),
            path: path.display().to_string(),
            why,
        };
        if path.as_os_str().is_empty() || path.file_name().is_none() {
            return Err(refuse(
                "is not a file name; give a file such as out/run.mcap".into(),
            ));
        }
        if path.is_dir() {
            return Err(refuse("is a folder; give a file name".into()));
        }
        if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            if !dir.is_dir() {
                return Err(refuse(format!(
                    "the folder {} does not exist",
                    dir.display()
                )));
            }
        }
        let mut target = path.to_path_buf();
        let mut direct = false;
        if let Ok(meta) = path.symlink_metadata() {
            let ft = meta.file_type();
            if ft.is_symlink() {
                let resolved = path.canonicalize().map_err(|e| {
                    refuse(format!(
                        "is a symbolic link whose target cannot be resolved ({e}); give a plain file name"
                    ))
                })?;
                let to_device = std::fs::metadata(&resolved)
                    .map(|m| is_device(&m.file_type()))
                    .unwrap_or(false);
                if !to_device && !policy.follow_symlinks {
                    return Err(refuse(format!(
                        "is a symbolic link to {}; refusing to write through it (give another path, or --follow-symlinks to replace {})",
                        resolved.display(),
                        resolved.display()
                    )));
                }
                if resolved.is_dir() {
                    return Err(refuse("is a link to a folder; give a file name".into()));
                }
                target = resolved;
            }
            let meta = std::fs::metadata(&target).ok();
            if let Some(m) = &meta {
                let ft = m.file_type();
                if is_device(&ft) {
                    direct = true;
                } else if !ft.is_file() && !ft.is_dir() {
                    return Err(refuse(
                        "is a FIFO or socket; give a regular file or a device".into(),
                    ));
                }
            }
        }
        let canonical = canonical_target(&target).ok_or_else(|| {
            refuse(format!(
                "the folder of {} cannot be resolved",
                target.display()
            ))
        })?;
        let out_id = file_id(&target);
        for c in &policy.claimed {
            let same_path = canonical_target(&c.path).is_some_and(|p| p == canonical);
            let same_file = out_id.is_some() && file_id(&c.path) == out_id;
            if (same_path || same_file) && !direct {
                return Err(refuse(format!(
                    "is {} ({}); an output must not replace it, give another path",
                    c.what,
                    c.path.display()
                )));
            }
        }
        if direct {
            return Ok(Self {
                shown: path.to_path_buf(),
                target,
                canonical,
                temp: None,
                file: None,
                committed: false,
            });
        }
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut last = None;
        for k in 0..16 {
            let temp = dir.join(format!(".{name}.dthsim-{}-{k}.partial", std::process::id()));
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&temp)
            {
                Ok(f) => {
                    return Ok(Self {
                        shown: path.to_path_buf(),
                        target,
                        canonical,
                        temp: Some(temp),
                        file: Some(f),
                        committed: false,
                    })
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
                Err(e) => {
                    last = Some(e);
                    break;
                }
            }
        }
        let why = last.map(|e| format!(" ({e})")).unwrap_or_default();
        Err(refuse(format!(
            "the folder {} is not writable{why}",
            dir.display()
        )))
    }

    /// Like [`PendingFile::create`] with no claimed paths and symbolic links followed: the
    /// temporary-file-and-rename behaviour only (for library callers that check nothing).
    pub fn unchecked(path: &Path) -> Result<Self, SafeError> {
        Self::create(
            "output",
            path,
            &OutputPolicy {
                claimed: Vec::new(),
                follow_symlinks: true,
            },
        )
    }

    /// The path as given.
    pub fn path(&self) -> &Path {
        &self.shown
    }

    /// The canonical target (equal for two outputs naming the same file).
    pub fn canonical(&self) -> &Path {
        &self.canonical
    }

    /// Whether the target is a device written directly (no temporary file).
    pub fn is_device(&self) -> bool {
        self.temp.is_none()
    }

    /// The path to write to: the temporary file, or the device.
    pub fn write_path(&self) -> &Path {
        self.temp.as_deref().unwrap_or(&self.target)
    }

    /// The temporary file (a device is opened here, for writing). Taken once; later calls open
    /// the write path again.
    pub fn file(&mut self) -> io::Result<File> {
        match self.file.take() {
            Some(f) => Ok(f),
            None => std::fs::OpenOptions::new()
                .write(true)
                .truncate(self.temp.is_some())
                .create(self.temp.is_some())
                .open(self.write_path()),
        }
    }

    /// Flushes the written file to disk and renames it onto the target (`what` names the
    /// content in an error message).
    pub fn commit(mut self, what: &str) -> Result<(), SafeError> {
        let io_err = |source| SafeError::Io {
            path: self.shown.display().to_string(),
            what: what.to_string(),
            source,
        };
        self.file = None;
        if let Some(temp) = &self.temp {
            if let Ok(f) = File::open(temp) {
                f.sync_all().map_err(io_err)?;
            }
            std::fs::rename(temp, &self.target).map_err(io_err)?;
        }
        self.committed = true;
        Ok(())
    }

    /// Writes `bytes` and commits (a small file such as a CSV or a JSON object).
    pub fn write_all_and_commit(mut self, bytes: &[u8], what: &str) -> Result<(), SafeError> {
        use std::io::Write;
        let r = self.file().and_then(|mut f| {
            f.write_all(bytes)?;
            f.flush()
        });
        if let Err(source) = r {
            return Err(SafeError::Io {
                path: self.shown.display().to_string(),
                what: what.to_string(),
                source,
            });
        }
        self.commit(what)
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        if !self.committed {
            if let Some(temp) = &self.temp {
                let _ = std::fs::remove_file(temp);
            }
        }
    }
}

fn is_device(ft: &std::fs::FileType) -> bool {
    use std::os::unix::fs::FileTypeExt;
    ft.is_char_device() || ft.is_block_device()
}

/// Longest default file stem, characters.
pub const MAX_DEFAULT_NAME_CHARS: usize = 100;

/// A file stem built from a scenario name: path separators, control characters and characters
/// other shells treat specially become `_`, leading dots are dropped, the result is at most
/// [`MAX_DEFAULT_NAME_CHARS`] characters and never empty (`run` then). The file always lands
/// directly in the output folder.
pub fn default_output_name(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_control() || matches!(c, '/' | '\\' | ':' | '*' | '?' | '"' | '<' | '>' | '|') {
                '_'
            } else {
                c
            }
        })
        .collect();
    s = s.trim().trim_start_matches('.').to_string();
    let s: String = s.chars().take(MAX_DEFAULT_NAME_CHARS).collect();
    let s = s.trim_end().to_string();
    if s.is_empty() || s.chars().all(|c| c == '_' || c == '.') {
        "run".to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_names_stay_in_the_folder() {
        for (name, want) in [
            ("paper-l1-128m", "paper-l1-128m"),
            ("../../ESCAPED", "_.._ESCAPED"),
            ("/etc/passwd", "_etc_passwd"),
            ("", "run"),
            ("...", "run"),
            (".hidden", "hidden"),
            ("a\nb", "a_b"),
            ("//", "run"),
        ] {
            let got = default_output_name(name);
            assert_eq!(got, want, "{name:?}");
            assert!(!got.contains('/') && !got.starts_with('.') && !got.is_empty());
        }
        assert_eq!(
            default_output_name(&"x".repeat(1000)).len(),
            MAX_DEFAULT_NAME_CHARS
        );
    }

    #[test]
    fn refuses_inputs_symlinks_and_leaves_nothing_on_drop() {
        let base = std::env::temp_dir().join(format!("dthsim-safe-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        std::fs::create_dir_all(&base).unwrap();
        let input = base.join("sc.toml");
        std::fs::write(&input, "x").unwrap();
        let policy = OutputPolicy {
            claimed: vec![Claimed::new("the scenario file", &input)],
            follow_symlinks: false,
        };
        let e = PendingFile::create("-o", &input, &policy).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("is the scenario file"), "{e}");
        // through `..` and through a link
        let sub = base.join("d");
        std::fs::create_dir_all(&sub).unwrap();
        let e = PendingFile::create("-o", &sub.join("../sc.toml"), &policy).unwrap_err();
        assert!(e.to_string().contains("is the scenario file"), "{e}");
        let link = base.join("link.mcap");
        std::os::unix::fs::symlink(&input, &link).unwrap();
        let e = PendingFile::create("-o", &link, &policy).unwrap_err();
        assert!(e.to_string().contains("symbolic link"), "{e}");
        let follow = OutputPolicy {
            follow_symlinks: true,
            ..policy.clone()
        };
        let e = PendingFile::create("-o", &link, &follow).unwrap_err();
        assert!(e.to_string().contains("is the scenario file"), "{e}");
        // a hard link
        let hard = base.join("hard.toml");
        std::fs::hard_link(&input, &hard).unwrap();
        let e = PendingFile::create("-o", &hard, &policy).unwrap_err();
        assert!(e.to_string().contains("is the scenario file"), "{e}");
        assert_eq!(std::fs::read_to_string(&input).unwrap(), "x");
        // a good output: nothing at the target until commit, no temporary file after a drop
        let out = base.join("out.csv");
        let p = PendingFile::create("--csv", &out, &policy).unwrap();
        assert!(!out.exists());
        drop(p);
        let left: Vec<_> = std::fs::read_dir(&base).unwrap().collect();
        // sc.toml, d, link.mcap, hard.toml: no temporary file left
        assert_eq!(left.len(), 4, "{left:?}");
        let p = PendingFile::create("--csv", &out, &policy).unwrap();
        p.write_all_and_commit(b"a,b\n", "CSV").unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "a,b\n");
        let _ = std::fs::remove_dir_all(&base);
    }
}
