//! The output folder of a run: it holds this run's files only.
//!
//! Every file a run writes goes through [`OutDir`], which lists it; the list ends up in the
//! folder's `summary.json` (`files`). Before writing, [`OutDir::prepare`] removes the files the
//! previous run listed there, so `--no-plots` into a used folder leaves no old PNG beside the
//! new CSV. Files srp did not write are never touched.

use std::fs;
use std::io::BufWriter;
use std::path::{Component, Path, PathBuf};

use crate::CliError;

/// The manifest file of a run folder.
pub const SUMMARY: &str = "summary.json";

/// A prepared output folder and the files written into it so far.
#[derive(Debug)]
pub struct OutDir {
    root: PathBuf,
    option: &'static str,
    files: Vec<String>,
}

fn is_plain_relative(p: &str) -> bool {
    let path = Path::new(p);
    !p.is_empty() && path.components().all(|c| matches!(c, Component::Normal(_)))
}

/// The files the previous run listed in `dir/summary.json` (relative, inside `dir`), the
/// summary itself included; none if the folder holds no srp summary.
pub fn listed_files(dir: &Path) -> Vec<String> {
    let Ok(text) = fs::read_to_string(dir.join(SUMMARY)) else {
        return Vec::new();
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Vec::new();
    };
    if v.get("provenance").is_none() {
        return Vec::new();
    }
    let mut files: Vec<String> = v
        .get("files")
        .and_then(|f| f.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str())
                .filter(|s| is_plain_relative(s))
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default();
    if !files.iter().any(|f| f == SUMMARY) {
        files.push(SUMMARY.into());
    }
    files
}

impl OutDir {
    /// Make `root` ready for a run: create it, or clear the files of the previous run in it.
    /// `option` (e.g. `--out`) is named in every error: a path that is a file is bad input
    /// (exit 2), a folder that cannot be created or cleared is an I/O error (exit 3).
    pub fn prepare(root: &Path, option: &'static str) -> Result<Self, CliError> {
        if root.exists() && !root.is_dir() {
            return Err(CliError::usage(format!(
                "{option} {}: is a file, not a folder",
                root.display()
            )));
        }
        fs::create_dir_all(root).map_err(|e| {
            CliError::io(format!(
                "{option} {}: cannot create the folder: {e}",
                root.display()
            ))
        })?;
        for rel in listed_files(root) {
            let p = root.join(&rel);
            if p.is_file() {
                fs::remove_file(&p).map_err(|e| {
                    CliError::io(format!(
                        "{option} {}: cannot remove the previous run's {rel}: {e}",
                        root.display()
                    ))
                })?;
            }
            // Folders the previous run created and that are empty now go too.
            let mut parent = p.parent().map(Path::to_path_buf);
            while let Some(d) = parent {
                if d == root || fs::remove_dir(&d).is_err() {
                    break;
                }
                parent = d.parent().map(Path::to_path_buf);
            }
        }
        Ok(Self {
            root: root.to_path_buf(),
            option,
            files: Vec::new(),
        })
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The files written so far, relative to the folder, in order.
    pub fn files(&self) -> &[String] {
        &self.files
    }

    fn io_error(&self, rel: &str, e: impl std::fmt::Display) -> CliError {
        CliError::io(format!(
            "{} {}: cannot write {rel}: {e}",
            self.option,
            self.root.display()
        ))
    }

    fn path_for(&mut self, rel: &str) -> Result<PathBuf, CliError> {
        let path = self.root.join(rel);
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent).map_err(|e| self.io_error(rel, e))?;
        }
        if !self.files.iter().any(|f| f == rel) {
            self.files.push(rel.to_string());
        }
        Ok(path)
    }

    /// Write `bytes` to `rel` (a path inside the folder).
    pub fn write(&mut self, rel: &str, bytes: &[u8]) -> Result<PathBuf, CliError> {
        let path = self.path_for(rel)?;
        fs::write(&path, bytes).map_err(|e| self.io_error(rel, e))?;
        Ok(path)
    }

    /// Stream into `rel` with `fill`, which writes the content.
    pub fn write_with(
        &mut self,
        rel: &str,
        fill: impl FnOnce(&mut BufWriter<fs::File>) -> std::io::Result<()>,
    ) -> Result<PathBuf, CliError> {
        use std::io::Write as _;
        let path = self.path_for(rel)?;
        let file = fs::File::create(&path).map_err(|e| self.io_error(rel, e))?;
        let mut w = BufWriter::new(file);
        fill(&mut w)
            .and_then(|()| w.flush())
            .map_err(|e| self.io_error(rel, e))?;
        Ok(path)
    }

    /// A path for a file that another writer (the plotter) fills; listed like the others.
    pub fn reserve(&mut self, rel: &str) -> Result<PathBuf, CliError> {
        self.path_for(rel)
    }

    /// The option this folder came from (for messages).
    pub fn option(&self) -> &'static str {
        self.option
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_run_removes_the_first_runs_files_only() {
        let dir = std::env::temp_dir().join(format!("srp-outdir-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let mut o = OutDir::prepare(&dir, "--out").unwrap();
        o.write("a.png", b"x").unwrap();
        o.write("sub/b.csv", b"y").unwrap();
        let manifest = serde_json::json!({"provenance": {}, "files": o.files()});
        o.write(SUMMARY, manifest.to_string().as_bytes()).unwrap();
        fs::write(dir.join("mine.txt"), "user file").unwrap();
        let o2 = OutDir::prepare(&dir, "--out").unwrap();
        assert!(o2.files().is_empty());
        assert!(!dir.join("a.png").exists());
        assert!(!dir.join("sub").exists());
        assert!(!dir.join(SUMMARY).exists());
        assert!(dir.join("mine.txt").exists());
        let e = OutDir::prepare(&dir.join("mine.txt"), "--out").unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().starts_with("--out"));
        let _ = fs::remove_dir_all(&dir);
        assert!(!is_plain_relative("../x") && !is_plain_relative("/etc/x"));
    }
}
