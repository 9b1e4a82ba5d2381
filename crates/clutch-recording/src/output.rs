//! Output files that replace their target only when they are complete, and a check that an
//! output is not the file it is made from.
//!
//! Every writer of the workspace goes through [`OutputFile`]: the recorder
//! ([`Recorder::create`](crate::recording::Recorder::create)), replay, `reproduce`'s reports,
//! the Python `write_recording`. A run that fails leaves an existing target byte for byte as
//! it was; a run that is killed leaves it too, plus at most the temporary file, which holds
//! everything flushed so far (for a recording: every complete chunk).

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Component, Path, PathBuf};

/// Whether `a` and `b` name the same file: the same device and inode on Unix (so a second
/// spelling, a symbolic link or a hard link is noticed), the same canonical path elsewhere.
/// `false` when either does not exist or cannot be inspected (opening it would then fail
/// with the operating system's reason).
pub fn same_file(a: &Path, b: &Path) -> bool {
    let (Ok(ma), Ok(mb)) = (fs::metadata(a), fs::metadata(b)) else {
        return false;
    };
    identical(a, &ma, b, &mb)
}

#[cfg(unix)]
fn identical(_: &Path, ma: &fs::Metadata, _: &Path, mb: &fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    (ma.dev(), ma.ino()) == (mb.dev(), mb.ino())
}

#[cfg(not(unix))]
fn identical(a: &Path, _: &fs::Metadata, b: &Path, _: &fs::Metadata) -> bool {
    matches!((fs::canonicalize(a), fs::canonicalize(b)), (Ok(x), Ok(y)) if x == y)
}

/// The identity of an existing file: device and inode on Unix (what [`same_file`]
/// compares), `None` elsewhere and for a file that cannot be inspected.
pub fn file_id(path: &Path) -> Option<(u64, u64)> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        None
    }
}

/// How many symbolic links [`resolved_target`] follows, as the operating systems' own limit.
const MAX_LINKS: u32 = 40;

/// The file an [`OutputFile`] for `path` replaces, as an absolute path without links, `.`
/// or `..`: for an existing file its canonical path; for a name that does not exist yet its
/// folder resolved (as far as it exists) and the name, or where a dangling link points.
/// Two paths with the same resolved target name one output, however they are spelt.
pub fn resolved_target(path: &Path) -> PathBuf {
    resolve(path, MAX_LINKS)
}

fn resolve(path: &Path, links: u32) -> PathBuf {
    if let Ok(p) = fs::canonicalize(path) {
        return p;
    }
    if let Some(link) = dangling_link_target(path).filter(|_| links > 0) {
        return resolve(&link, links - 1);
    }
    // A name that does not exist: its folder resolved, then the name; a folder that does
    // not exist is no link, so `..` after it is its parent.
    let dir = path.parent().map(|d| if d.as_os_str().is_empty() { Path::new(".") } else { d });
    match (dir, path.components().next_back()) {
        (Some(dir), Some(Component::Normal(name))) => resolve(dir, links).join(name),
        (Some(dir), Some(Component::ParentDir)) => {
            let mut p = resolve(dir, links);
            p.pop();
            p
        }
        _ => std::path::absolute(path).unwrap_or_else(|_| path.to_owned()),
    }
}

/// Whether `a` and `b` name one file, existing or not: the same resolved target
/// ([`resolved_target`]: spellings, `.`, `..`, symbolic links) or, for existing files, the
/// same file ([`same_file`]: hard links too).
pub fn names_one_file(a: &Path, b: &Path) -> bool {
    resolved_target(a) == resolved_target(b) || same_file(a, b)
}

/// Every file a command reads and writes, checked before anything runs: no output may be
/// an input or another output, under any spelling or link ([`names_one_file`]).
///
/// Each command puts its inputs and then its outputs into one plan (`--out`, `--json`,
/// `--summary`, every recording of `--record-dir`, the files of `reproduce`'s folder), so
/// that a clash is a usage error before a file is opened, never a file replaced.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct OutputPlan {
    /// Every file in the plan, with what it is, as a clash would name it (`the input
    /// in.mcap`, `the file of --out t.md`).
    files: Vec<(String, PathBuf)>,
}

/// An output of an [`OutputPlan`] that names a file the plan already holds.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what} {path} is {clash}: refused before anything ran", path = .path.display())]
pub struct PlanClash {
    /// The option or role of the refused output (`--json`, `the recording of realistic seed 1`).
    pub what: String,
    /// Its path.
    pub path: PathBuf,
    /// What else the path names, as text (`the input in.mcap`, `the file of --out o.md`).
    pub clash: String,
}

impl OutputPlan {
    /// An empty plan.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a file the command reads.
    pub fn input(&mut self, path: impl Into<PathBuf>) {
        let path = path.into();
        self.known(format!("the input {}", path.display()), path);
    }

    /// Adds a file described as `description` that is checked elsewhere (a fleet's outputs,
    /// each against its input by the replay): later outputs may not name it.
    pub fn known(&mut self, description: impl Into<String>, path: impl Into<PathBuf>) {
        self.files.push((description.into(), path.into()));
    }

    /// Adds a file the command writes, refused if it names a file already in the plan.
    ///
    /// # Errors
    /// [`PlanClash`] naming the first file it clashes with.
    pub fn output(&mut self, what: impl Into<String>, path: impl Into<PathBuf>) -> Result<(), PlanClash> {
        let (what, path) = (what.into(), path.into());
        if let Some((clash, _)) = self.files.iter().find(|(_, p)| names_one_file(p, &path)) {
            return Err(PlanClash { what, path, clash: clash.clone() });
        }
        self.files.push((format!("the file of {what} {}", path.display()), path));
        Ok(())
    }
}

/// Writes `contents` to a temporary file beside `path` and returns it complete but not in
/// place ([`PendingFile`]): the caller commits it once the command has succeeded.
///
/// # Errors
/// As [`OutputFile::create`] and the write.
pub fn write_pending(path: impl AsRef<Path>, contents: impl AsRef<[u8]>) -> io::Result<PendingFile> {
    let mut out = OutputFile::create(path)?;
    out.write_all(contents.as_ref())?;
    out.finish()
}

/// Buffer of the file writer, bytes.
const BUFFER: usize = 1 << 16;

/// How many temporary names are tried before giving up (they only collide with leftovers of
/// killed runs that had the same process id).
const TEMP_ATTEMPTS: u32 = 1000;

/// A file being written in place of `target`.
///
/// For a regular file (or a name that does not exist yet) the bytes go to a temporary file in
/// the target's directory, `<name>.partial-<pid>-<n>`; [`commit`](Self::commit) flushes it,
/// syncs it to disk and renames it over the target in one step. Dropped without `commit`
/// (an error, a panic), it removes the temporary file and the target is untouched. A symbolic
/// link is followed: the file it points to is replaced and the link stays. An existing file
/// must be writable, as if it were opened for writing, and the new file gets its
/// permissions. A hard link to the target keeps the old contents (the name is replaced, not
/// the file).
///
/// A target that exists and is not a regular file (`/dev/null`, a pipe, a terminal) is
/// written directly: it cannot be replaced, and there is nothing on it to protect.
#[derive(Debug)]
pub struct OutputFile {
    file: BufWriter<File>,
    target: PathBuf,
    /// The temporary file, until it is committed or removed; `None` when writing directly.
    temp: Option<PathBuf>,
}

impl OutputFile {
    /// Starts writing a replacement for `path`.
    ///
    /// # Errors
    /// `path` is a directory, an existing file is not writable, or the temporary file cannot
    /// be created in its directory.
    pub fn create(path: impl AsRef<Path>) -> io::Result<Self> {
        let path = path.as_ref();
        match fs::metadata(path) {
            // The operating system's own error (EISDIR), so that callers see its errno.
            Ok(m) if m.is_dir() => Err(OpenOptions::new()
                .write(true)
                .open(path)
                .err()
                .unwrap_or_else(|| io::Error::new(io::ErrorKind::IsADirectory, "is a directory"))),
            Ok(m) if !m.is_file() => {
                let file = OpenOptions::new().write(true).truncate(true).open(path)?;
                Ok(Self { file: BufWriter::with_capacity(BUFFER, file), target: path.to_owned(), temp: None })
            }
            Ok(m) => {
                let target = fs::canonicalize(path)?;
                // Opening it for writing (without truncating) checks the permission that
                // writing in place would have needed.
                drop(OpenOptions::new().write(true).open(&target)?);
                let (file, temp) = create_temp(&target)?;
                file.set_permissions(m.permissions())?;
                Ok(Self { file: BufWriter::with_capacity(BUFFER, file), target, temp: Some(temp) })
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                let target = dangling_link_target(path).unwrap_or_else(|| path.to_owned());
                let (file, temp) = create_temp(&target)?;
                Ok(Self { file: BufWriter::with_capacity(BUFFER, file), target, temp: Some(temp) })
            }
            Err(e) => Err(e),
        }
    }

    /// The file that [`commit`](Self::commit) replaces (a symbolic link resolved).
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The temporary file being written, if any (`None` after `commit` and for a target
    /// written directly).
    pub fn temp_path(&self) -> Option<&Path> {
        self.temp.as_deref()
    }

    /// Flushes, syncs the file to disk and renames it over the target, then syncs the
    /// directory so that the rename survives a power cut. Writes after `commit` go to the
    /// target itself. Committing twice does nothing more.
    ///
    /// # Errors
    /// The flush, sync or rename failed; the target is then untouched and the temporary file
    /// is removed when `self` is dropped.
    pub fn commit(&mut self) -> io::Result<()> {
        self.file.flush()?;
        let Some(temp) = &self.temp else {
            return Ok(());
        };
        self.file.get_ref().sync_all()?;
        fs::rename(temp, &self.target)?;
        self.temp = None;
        sync_directory(&self.target);
        Ok(())
    }
}

impl OutputFile {
    /// Flushes, syncs the file to disk and closes it without putting it in place: the
    /// complete file waits under its temporary name until the caller knows whether the
    /// command succeeded ([`PendingFile`]).
    ///
    /// # Errors
    /// The flush or sync failed; the temporary file is then removed.
    pub fn finish(mut self) -> io::Result<PendingFile> {
        self.file.flush()?;
        if self.temp.is_some() {
            self.file.get_ref().sync_all()?;
        }
        Ok(PendingFile { target: self.target.clone(), temp: self.temp.take() })
    }
}

/// A complete output not yet in place ([`OutputFile::finish`]): [`commit`](Self::commit)
/// renames it over its target once the command has succeeded, [`keep_beside`](Self::keep_beside)
/// gives a result worth keeping from a failed command a new name beside the target, never
/// the name of an existing file; dropped, it is removed and the target stays as it was.
#[derive(Debug)]
pub struct PendingFile {
    target: PathBuf,
    /// The temporary file; `None` once placed, and for a target written directly.
    temp: Option<PathBuf>,
}

impl PendingFile {
    /// The file [`commit`](Self::commit) replaces.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Where the bytes are now: the temporary file (or the target, written directly).
    pub fn path(&self) -> &Path {
        self.temp.as_deref().unwrap_or(&self.target)
    }

    /// Renames the file over its target and syncs the folder; returns the target.
    ///
    /// # Errors
    /// The rename failed; the target is then untouched and the temporary file removed.
    pub fn commit(mut self) -> io::Result<PathBuf> {
        if let Some(temp) = &self.temp {
            fs::rename(temp, &self.target)?;
            self.temp = None;
            sync_directory(&self.target);
        }
        Ok(self.target.clone())
    }

    /// Gives the file the first free name of `<stem>.<tag><ext>`, `<stem>.<tag>-2<ext>`, ...
    /// beside the target (`out.mcap` with the tag `damaged`: `out.damaged.mcap`) and returns
    /// it. The name is taken by a hard link, which fails rather than replace a file created
    /// meanwhile; where the file system has no hard links, by a rename to a name checked to be
    /// free. A target written directly has nothing to keep: its path is returned.
    ///
    /// # Errors
    /// No name could be taken; the temporary file is then removed.
    pub fn keep_beside(mut self, tag: &str) -> io::Result<PathBuf> {
        let Some(temp) = self.temp.clone() else {
            return Ok(self.target.clone());
        };
        let mut last = None;
        for n in 1..TEMP_ATTEMPTS {
            let name = beside_name(&self.target, tag, n)?;
            let taken = match fs::hard_link(&temp, &name) {
                Ok(()) => fs::remove_file(&temp),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
                    last = Some(e);
                    continue;
                }
                Err(_) if fs::symlink_metadata(&name).is_err() => fs::rename(&temp, &name),
                Err(e) => {
                    last = Some(e);
                    continue;
                }
            };
            taken?;
            self.temp = None;
            sync_directory(&name);
            return Ok(name);
        }
        Err(last.unwrap_or_else(|| io::Error::other("no free name left beside the target")))
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        if let Some(temp) = self.temp.take() {
            let _ = fs::remove_file(temp);
        }
    }
}

/// `<stem>.<tag><ext>` beside `target` for `n` = 1, `<stem>.<tag>-<n><ext>` after that.
fn beside_name(target: &Path, tag: &str, n: u32) -> io::Result<PathBuf> {
    let stem = target.file_stem().ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file name"))?;
    let mut name = stem.to_owned();
    name.push(format!(".{tag}"));
    if n > 1 {
        name.push(format!("-{n}"));
    }
    if let Some(ext) = target.extension() {
        name.push(".");
        name.push(ext);
    }
    Ok(target.with_file_name(name))
}

/// Creates `<target name>.partial-<pid>-<n>` beside `target`, a name no other file has.
fn create_temp(target: &Path) -> io::Result<(File, PathBuf)> {
    let name = target.file_name().ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file name"))?;
    let dir = target.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut last = None;
    for n in 0..TEMP_ATTEMPTS {
        let mut temp_name = name.to_owned();
        temp_name.push(format!(".partial-{}-{n}", std::process::id()));
        let temp = dir.join(temp_name);
        match OpenOptions::new().write(true).create_new(true).open(&temp) {
            Ok(file) => return Ok((file, temp)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| io::Error::other("no temporary name left")))
}

/// Where a symbolic link that points to nothing (yet) points, resolved against its own
/// directory; `None` if `path` is not such a link.
fn dangling_link_target(path: &Path) -> Option<PathBuf> {
    if !fs::symlink_metadata(path).ok()?.file_type().is_symlink() {
        return None;
    }
    let link = fs::read_link(path).ok()?;
    Some(path.parent().map_or(link.clone(), |dir| dir.join(&link)))
}

/// Syncs the directory holding `file`, so that a rename in it reaches the disk. Best effort:
/// some file systems refuse to sync a directory, and the data itself is already synced.
fn sync_directory(file: &Path) {
    #[cfg(unix)]
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = file;
}

impl Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file.write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.file.write_all(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

impl Seek for OutputFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.file.seek(pos)
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        if let Some(temp) = self.temp.take() {
            let _ = fs::remove_file(temp);
        }
    }
}

/// Writes `contents` as the new `path`, through an [`OutputFile`].
///
/// # Errors
/// As [`OutputFile::create`] and [`OutputFile::commit`], or a failed write.
pub fn write(path: impl AsRef<Path>, contents: impl AsRef<[u8]>) -> io::Result<()> {
    let mut out = OutputFile::create(path)?;
    out.write_all(contents.as_ref())?;
    out.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("clutch-output-tests-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    /// The names in `d`, sorted.
    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        v.sort();
        v
    }

    #[test]
    fn the_target_changes_only_on_commit() {
        let d = dir("commit");
        let target = d.join("out.txt");
        fs::write(&target, "old").unwrap();
        let mut out = OutputFile::create(&target).unwrap();
        out.write_all(b"new contents").unwrap();
        out.flush().unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"old");
        let temp = out.temp_path().unwrap().to_owned();
        assert_eq!(fs::read(&temp).unwrap(), b"new contents");
        assert!(temp.file_name().unwrap().to_str().unwrap().starts_with("out.txt.partial-"));
        out.commit().unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"new contents");
        assert_eq!(names(&d), ["out.txt"]);
        drop(out);
        assert_eq!(names(&d), ["out.txt"]);
    }

    #[test]
    fn a_dropped_output_leaves_the_target_and_no_temporary_file() {
        let d = dir("drop");
        let target = d.join("out.txt");
        fs::write(&target, "old").unwrap();
        let mut out = OutputFile::create(&target).unwrap();
        out.write_all(b"half").unwrap();
        drop(out);
        assert_eq!(fs::read(&target).unwrap(), b"old");
        assert_eq!(names(&d), ["out.txt"]);
        // A new file does not appear at all.
        drop(OutputFile::create(d.join("new.txt")).unwrap());
        assert_eq!(names(&d), ["out.txt"]);
    }

    #[cfg(unix)]
    #[test]
    fn links_are_followed_and_identities_compared() {
        let d = dir("links");
        let real = d.join("real.txt");
        fs::write(&real, "old").unwrap();
        let link = d.join("link.txt");
        std::os::unix::fs::symlink("real.txt", &link).unwrap();
        let hard = d.join("hard.txt");
        fs::hard_link(&real, &hard).unwrap();
        for other in [
            real.clone(),
            link.clone(),
            hard.clone(),
            d.join(".").join("real.txt"),
            d.join("..").join(d.file_name().unwrap()).join("real.txt"),
        ] {
            assert!(same_file(&real, &other), "{}", other.display());
            assert!(same_file(&other, &real), "{}", other.display());
        }
        assert!(!same_file(&real, &d.join("missing.txt")));
        fs::write(d.join("other.txt"), "old").unwrap();
        assert!(!same_file(&real, &d.join("other.txt")));
        // Writing through the link replaces the file it points to; the link stays a link.
        write(&link, "new").unwrap();
        assert!(fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(fs::read(&real).unwrap(), b"new");
        // The hard link keeps the old contents: its name was not replaced.
        assert_eq!(fs::read(&hard).unwrap(), b"old");
        // A dangling link gets its file created.
        std::os::unix::fs::symlink("later.txt", d.join("dangling.txt")).unwrap();
        write(d.join("dangling.txt"), "x").unwrap();
        assert_eq!(fs::read(d.join("later.txt")).unwrap(), b"x");
    }

    #[test]
    fn a_pending_file_is_placed_kept_beside_or_removed() {
        let d = dir("pending");
        let target = d.join("out.mcap");
        fs::write(&target, "old").unwrap();
        let pending = |contents: &str| {
            let mut out = OutputFile::create(&target).unwrap();
            out.write_all(contents.as_bytes()).unwrap();
            let p = out.finish().unwrap();
            assert_eq!(fs::read(p.path()).unwrap(), contents.as_bytes());
            assert_eq!(p.target(), fs::canonicalize(&target).unwrap());
            p
        };
        // Dropped: removed, the target as it was.
        drop(pending("one"));
        assert_eq!(names(&d), ["out.mcap"]);
        assert_eq!(fs::read(&target).unwrap(), b"old");
        // Kept beside: a new name each time, never one that exists.
        fs::write(d.join("out.damaged-3.mcap"), "someone else's").unwrap();
        for (contents, want) in
            [("two", "out.damaged.mcap"), ("three", "out.damaged-2.mcap"), ("four", "out.damaged-4.mcap")]
        {
            let kept = pending(contents).keep_beside("damaged").unwrap();
            assert_eq!(kept.file_name().unwrap(), want);
            assert_eq!(fs::read(&kept).unwrap(), contents.as_bytes());
        }
        assert_eq!(fs::read(d.join("out.damaged-3.mcap")).unwrap(), b"someone else's");
        assert_eq!(fs::read(&target).unwrap(), b"old");
        // Committed: over the target, nothing left beside it.
        assert_eq!(pending("five").commit().unwrap(), fs::canonicalize(&target).unwrap());
        assert_eq!(fs::read(&target).unwrap(), b"five");
        assert_eq!(
            names(&d),
            ["out.damaged-2.mcap", "out.damaged-3.mcap", "out.damaged-4.mcap", "out.damaged.mcap", "out.mcap"]
        );
        // A name without an extension.
        let mut out = OutputFile::create(d.join("bare")).unwrap();
        out.write_all(b"x").unwrap();
        assert_eq!(out.finish().unwrap().keep_beside("unstable").unwrap().file_name().unwrap(), "bare.unstable");
    }

    #[cfg(unix)]
    #[test]
    fn resolved_targets_name_one_file_however_spelt() {
        let d = dir("resolved");
        let canonical = fs::canonicalize(&d).unwrap();
        fs::write(d.join("real.txt"), "x").unwrap();
        std::os::unix::fs::symlink("real.txt", d.join("link.txt")).unwrap();
        std::os::unix::fs::symlink("later.txt", d.join("dangling.txt")).unwrap();
        std::os::unix::fs::symlink("loop-b", d.join("loop-a")).unwrap();
        std::os::unix::fs::symlink("loop-a", d.join("loop-b")).unwrap();
        let real = canonical.join("real.txt");
        for spelling in [d.join("real.txt"), d.join("link.txt"), d.join(".").join("real.txt")] {
            assert_eq!(resolved_target(&spelling), real, "{}", spelling.display());
        }
        // Names that do not exist yet: their folder resolved; a dangling link where it points.
        assert_eq!(resolved_target(&d.join("new.txt")), canonical.join("new.txt"));
        assert_eq!(resolved_target(&d.join("dangling.txt")), canonical.join("later.txt"));
        assert_eq!(resolved_target(&d.join("missing").join("new.txt")), canonical.join("missing").join("new.txt"));
        let round = d.join("missing").join("..").join("missing").join("new.txt");
        assert_eq!(resolved_target(&round), canonical.join("missing").join("new.txt"));
        // A loop of links ends.
        assert!(resolved_target(&d.join("loop-a")).starts_with(&canonical));
        assert_eq!(file_id(&d.join("link.txt")), file_id(&d.join("real.txt")));
        assert!(file_id(&d.join("real.txt")).is_some() && file_id(&d.join("new.txt")).is_none());
    }

    #[cfg(unix)]
    #[test]
    fn permissions_are_kept_and_respected() {
        use std::os::unix::fs::PermissionsExt;
        let d = dir("perm");
        let target = d.join("out.txt");
        fs::write(&target, "old").unwrap();
        fs::set_permissions(&target, fs::Permissions::from_mode(0o640)).unwrap();
        write(&target, "new").unwrap();
        assert_eq!(fs::metadata(&target).unwrap().permissions().mode() & 0o777, 0o640);
        // A directory is refused before anything is written.
        let e = OutputFile::create(&d).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::IsADirectory);
        // Not a regular file: written directly.
        write("/dev/null", "discarded").unwrap();
    }
}
