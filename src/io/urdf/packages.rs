//! `package://NAME/rest` resolution, as ROS tools do it, within the file rules of
//! [`crate::io::files`].
//!
//! A package NAME is looked for, in this order:
//! 1. in each search root — the entries of `ROS_PACKAGE_PATH`, then the folders passed in
//!    (`--package-path`, `--allow-dir`) — the root itself and its immediate sub-folders: a
//!    folder named NAME, or one holding a `package.xml` whose `<name>` is NAME;
//! 2. the URDF's folder and its ancestors, with the same test.
//!
//! At most [`MAX_FOLDERS_SCANNED`] folders are looked at per search root, so a huge root cannot
//! stall a load.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::io::files::{self, FileRef};

/// The most sub-folders of one search root that are looked at.
pub const MAX_FOLDERS_SCANNED: usize = 4096;

/// Finds packages by name, remembering what it found and which `package.xml` files it read.
#[derive(Debug, Default)]
pub(super) struct Packages {
    roots: Vec<PathBuf>,
    ancestors: Vec<PathBuf>,
    found: HashMap<String, Option<PathBuf>>,
    /// Every `package.xml` read.
    pub inputs: Vec<FileRef>,
}

/// The entries of `ROS_PACKAGE_PATH` (empty when unset).
pub fn ros_package_path() -> Vec<PathBuf> {
    std::env::var_os("ROS_PACKAGE_PATH")
        .map(|v| {
            std::env::split_paths(&v)
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        })
        .unwrap_or_default()
}

impl Packages {
    /// Packages of a URDF in `urdf_dir`, searched in `roots` first.
    pub fn new(urdf_dir: &Path, roots: &[PathBuf]) -> Self {
        let ancestors = std::fs::canonicalize(urdf_dir)
            .map(|d| d.ancestors().map(Path::to_path_buf).collect())
            .unwrap_or_default();
        Self {
            roots: roots.to_vec(),
            ancestors,
            ..Self::default()
        }
    }

    /// The package roots found so far.
    pub fn found(&self) -> impl Iterator<Item = &PathBuf> {
        self.found.values().flatten()
    }

    /// The folder of package `name` (resolved), if any.
    pub fn find(&mut self, name: &str) -> Option<PathBuf> {
        if let Some(f) = self.found.get(name) {
            return f.clone();
        }
        let found = self.search(name);
        self.found.insert(name.to_string(), found.clone());
        found
    }

    fn search(&mut self, name: &str) -> Option<PathBuf> {
        if name.is_empty() || name.contains(['/', '\\', '\0']) || name == "." || name == ".." {
            return None;
        }
        for root in self.roots.clone() {
            if self.is_package(&root, name) {
                return std::fs::canonicalize(&root).ok();
            }
            let Ok(entries) = std::fs::read_dir(&root) else {
                continue;
            };
            let mut subs: Vec<PathBuf> = entries
                .take(MAX_FOLDERS_SCANNED)
                .filter_map(Result::ok)
                .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
                .map(|e| e.path())
                .collect();
            subs.sort();
            // a folder named NAME first, then package.xml names
            if let Some(s) = subs
                .iter()
                .find(|s| s.file_name().is_some_and(|f| f == name))
            {
                return std::fs::canonicalize(s).ok();
            }
            for s in subs {
                if self.package_xml_names(&s, name) {
                    return std::fs::canonicalize(&s).ok();
                }
            }
        }
        self.ancestors
            .clone()
            .into_iter()
            .find(|a| self.is_package(a, name))
    }

    fn is_package(&mut self, dir: &Path, name: &str) -> bool {
        dir.file_name().is_some_and(|f| f == name) || self.package_xml_names(dir, name)
    }

    /// Whether `dir/package.xml` exists and its `<name>` is `name`.
    fn package_xml_names(&mut self, dir: &Path, name: &str) -> bool {
        let p = dir.join("package.xml");
        if !p.is_file() {
            return false;
        }
        let Ok(read) = files::read(&p, files::Kind::Xml) else {
            return false;
        };
        let text = String::from_utf8_lossy(&read.bytes);
        let Ok(doc) = roxmltree::Document::parse(&text) else {
            return false;
        };
        let is = doc
            .root_element()
            .children()
            .find(|c| c.has_tag_name("name"))
            .and_then(|c| c.text())
            .is_some_and(|t| t.trim() == name);
        if is && !self.inputs.iter().any(|i| i.id == read.file.id) {
            self.inputs.push(
                read.file
                    .described("a package.xml the URDF's packages are named by"),
            );
        }
        is
    }
}

/// Splits `package://NAME/rest` into NAME and rest. Extra slashes after the scheme
/// (`package:///NAME/…`, as some exporters write it) are read as one.
pub(super) fn split_package_uri(uri: &str) -> Option<(&str, &str)> {
    let rest = uri.strip_prefix("package://")?.trim_start_matches('/');
    Some(rest.split_once('/').unwrap_or((rest, "")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn package_uris_split() {
        assert_eq!(
            split_package_uri("package://p/a/b.stl"),
            Some(("p", "a/b.stl"))
        );
        assert_eq!(
            split_package_uri("package:///p/a/b.stl"),
            Some(("p", "a/b.stl"))
        );
        assert_eq!(split_package_uri("meshes/a.stl"), None);
    }

    #[test]
    fn packages_by_folder_name_and_package_xml() {
        let dir = std::env::temp_dir().join(format!("ikp-pkgs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("ws/src/some_folder/urdf")).unwrap();
        std::fs::create_dir_all(dir.join("ws/src/by_name")).unwrap();
        std::fs::write(
            dir.join("ws/src/some_folder/package.xml"),
            "<package format=\"2\"><name>my_robot</name></package>",
        )
        .unwrap();
        let urdf_dir = dir.join("ws/src/some_folder/urdf");
        // through a search root's sub-folders
        let mut p = Packages::new(&dir, &[dir.join("ws/src")]);
        assert_eq!(
            p.find("my_robot"),
            Some(std::fs::canonicalize(dir.join("ws/src/some_folder")).unwrap())
        );
        assert_eq!(p.inputs.len(), 1);
        assert!(p.find("by_name").is_some());
        assert!(p.find("nothing").is_none());
        assert!(p.find("..").is_none());
        // through the URDF's ancestors
        let mut p = Packages::new(&urdf_dir, &[]);
        assert!(p.find("my_robot").is_some());
        assert!(p.find("ws").is_some());
        assert!(p.find("by_name").is_none());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
