//! `package://NAME/rest` resolution, as ROS tools do it, within the file rules of
//! [`crate::io::files`].
//!
//! A package NAME is looked for, in this order:
//! 1. in each search root — the entries of `ROS_PACKAGE_PATH`, then the folders passed in
//!    (`--package-path`, `--allow-dir`) — the root itself and its immediate sub-folders: a
//!    folder named NAME, or one holding a `package.xml` whose `<name>` is NAME (the user chose
//!    these folders);
//! 2. the URDF's folder and its ancestors: one holding a `package.xml` whose `<name>` is NAME
//!    (ROS's rule), else one named NAME that holds a `package.xml` (a package root whose folder
//!    is what the URIs name, as an install's `share/NAME/`). An ancestor without a
//!    `package.xml` (`/tmp`, `/home`) is never a package, whatever its name.
//!
//! Once found, `package://NAME/rest` resolves to a file inside that package's folder or not at
//! all (see [`resolve_in`]): `rest` is relative to the package, and neither `..`, an absolute
//! path nor a symbolic link takes it out.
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
        let ancestors = self.ancestors.clone();
        if let Some(a) = ancestors.iter().find(|a| self.package_xml_names(a, name)) {
            return Some(a.clone());
        }
        // a package root named like the package whose package.xml says another name (an
        // install's `share/NAME/`, or example-robot-data's folder): still a package, unlike a
        // plain folder that merely has the name
        ancestors
            .into_iter()
            .find(|a| a.file_name().is_some_and(|f| f == name) && self.holds_package_xml(a))
    }

    /// Whether `dir/package.xml` is a package manifest (any name), remembered as an input.
    fn holds_package_xml(&mut self, dir: &Path) -> bool {
        let p = dir.join("package.xml");
        if !p.is_file() {
            return false;
        }
        let Ok(read) = files::read(&p, files::Kind::Xml) else {
            return false;
        };
        let is = package_name(&read.bytes).is_some();
        if is && !self.inputs.iter().any(|i| i.id == read.file.id) {
            self.inputs.push(
                read.file
                    .described("a package.xml the URDF's packages are named by"),
            );
        }
        is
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
        let is = package_name(&read.bytes).is_some_and(|n| n == name);
        if is && !self.inputs.iter().any(|i| i.id == read.file.id) {
            self.inputs.push(
                read.file
                    .described("a package.xml the URDF's packages are named by"),
            );
        }
        is
    }
}

/// The package name a `package.xml` gives (its root's `<name>`, trimmed); `None` when the bytes
/// are no such file (not XML, nested past [`crate::io::xml::MAX_DEPTH`], or no `<name>`).
pub fn package_name(bytes: &[u8]) -> Option<String> {
    let text = String::from_utf8_lossy(bytes);
    crate::io::xml::check_depth(text.as_bytes()).ok()?;
    let doc = roxmltree::Document::parse(&text).ok()?;
    let name = doc
        .root_element()
        .children()
        .find(|c| c.has_tag_name("name"))?
        .text()?
        .trim()
        .to_string();
    Some(name)
}

/// The file `rest` of the package whose (resolved) folder is `root`: `rest` is read relative to
/// it (leading slashes dropped, as ROS joins them), and the file it names, its symbolic links
/// followed, must lie inside `root`. `Err` says why not, without telling what exists outside.
pub(super) fn resolve_in(root: &Path, rest: &str) -> Result<PathBuf, String> {
    let shown = rest.escape_debug();
    let rel = rest.trim_start_matches(['/', '\\']);
    if rel.is_empty() {
        return Err("it names the package's folder, not a file".into());
    }
    if rel.contains('\0') {
        return Err(format!("'{shown}' contains a NUL byte"));
    }
    let rel_path = Path::new(rel);
    let outside = || {
        format!(
            "'{shown}' leads outside the package's folder {} ('..', absolute paths and \
             symbolic links may not leave it)",
            root.display()
        )
    };
    if rel_path.has_root()
        || rel_path.components().any(|c| {
            matches!(
                c,
                std::path::Component::Prefix(_) | std::path::Component::RootDir
            )
        })
    {
        return Err(outside());
    }
    let candidate = root.join(rel_path);
    match std::fs::canonicalize(&candidate) {
        Ok(real) if real.starts_with(root) => Ok(real),
        Ok(_) => Err(outside()),
        Err(e) => {
            // "missing" only where the nearest existing folder is inside the package and the
            // name is no (broken) link; anything else reads as outside
            let is_link = std::fs::symlink_metadata(&candidate).is_ok();
            let folder_inside = candidate
                .ancestors()
                .skip(1)
                .find_map(|a| std::fs::canonicalize(a).ok())
                .is_some_and(|r| r.starts_with(root));
            if !is_link && folder_inside {
                Err(format!(
                    "cannot read '{shown}' in the package: {}",
                    files::io_reason(&e)
                ))
            } else {
                Err(outside())
            }
        }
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
        // through the URDF's ancestors: by package.xml, never by the name of a folder without one
        let mut p = Packages::new(&urdf_dir, &[]);
        assert!(p.find("my_robot").is_some());
        assert_eq!(
            p.find("some_folder"),
            p.find("my_robot"),
            "a package root by its folder"
        );
        assert!(p.find("ws").is_none());
        assert!(p.find("src").is_none());
        assert!(p.find("by_name").is_none());
        // inside the package only
        let root = p.find("my_robot").unwrap();
        std::fs::write(dir.join("ws/src/some_folder/urdf/a.stl"), "solid a").unwrap();
        std::fs::write(dir.join("ws/secret.stl"), "solid s").unwrap();
        assert!(resolve_in(&root, "urdf/a.stl").is_ok());
        assert!(resolve_in(&root, "/urdf/a.stl").is_ok());
        assert!(resolve_in(&root, "urdf/../urdf/a.stl").is_ok());
        for bad in ["../../secret.stl", "urdf/../../../secret.stl"] {
            let e = resolve_in(&root, bad).unwrap_err();
            assert!(e.contains("leads outside the package"), "{bad}: {e}");
        }
        let e = resolve_in(&root, "urdf/missing.stl").unwrap_err();
        assert!(e.contains("cannot read"), "{e}");
        let e = resolve_in(&root, "../../missing.stl").unwrap_err();
        assert!(e.contains("leads outside"), "{e}");
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(dir.join("ws/secret.stl"), root.join("link.stl")).unwrap();
            assert!(resolve_in(&root, "link.stl")
                .unwrap_err()
                .contains("leads outside"));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
