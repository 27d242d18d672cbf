//! Mesh file names → paths, without a ROS install.
//!
//! * `package://NAME/rest`: the folder `NAME` holding a `package.xml`,
//!   looked for, in this order, in the configured search path
//!   ([`PackageResolver::search_path`], `--package-path` on the command
//!   line), in every entry of `ROS_PACKAGE_PATH` (`:`-separated; packages
//!   may sit anywhere below an entry, as rospack finds them, searched to a
//!   depth of [`MAX_DEPTH`]), in `share/` of every entry of
//!   `AMENT_PREFIX_PATH` (as ament_index finds installed packages), and
//!   last in the folders above the URDF (a source checkout).
//! * `file:///abs/path` and absolute paths: as they are.
//! * anything else: relative to the URDF's folder.

use std::path::{Path, PathBuf};

use super::error::HandError;

/// How deep below a `ROS_PACKAGE_PATH` entry or search-path folder a
/// package folder is looked for.
pub const MAX_DEPTH: usize = 4;

/// Finds the folders of ROS packages named in `package://` URIs.
#[derive(Debug, Clone, Default)]
pub struct PackageResolver {
    /// Folders searched first (packages in them or below them).
    pub search_path: Vec<PathBuf>,
    /// `ROS_PACKAGE_PATH` entries.
    pub ros_package_path: Vec<PathBuf>,
    /// `AMENT_PREFIX_PATH` entries (their `share/` is searched).
    pub ament_prefix_path: Vec<PathBuf>,
}

/// Why a mesh name did not resolve (turned into a [`HandError`] naming the link).
#[derive(Debug)]
pub enum ResolveError {
    Package {
        package: String,
        searched: Vec<PathBuf>,
    },
    Missing {
        tried: Vec<PathBuf>,
    },
}

impl ResolveError {
    /// The [`HandError`] for the mesh `filename` of `link` in `file`.
    pub fn into_error(self, file: &Path, link: &str, filename: &str) -> HandError {
        let join = |v: &[PathBuf]| {
            if v.is_empty() {
                "(nothing: no search path is set)".to_string()
            } else {
                v.iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        };
        match self {
            ResolveError::Package { package, searched } => HandError::MissingPackage {
                file: file.to_path_buf(),
                link: link.into(),
                filename: filename.into(),
                package,
                searched: join(&searched),
            },
            ResolveError::Missing { tried } => HandError::MissingMesh {
                file: file.to_path_buf(),
                link: link.into(),
                filename: filename.into(),
                tried: join(&tried),
            },
        }
    }
}

fn split_paths(v: Option<std::ffi::OsString>) -> Vec<PathBuf> {
    v.map(|s| {
        std::env::split_paths(&s)
            .filter(|p| !p.as_os_str().is_empty())
            .collect()
    })
    .unwrap_or_default()
}

impl PackageResolver {
    /// The search path `extra`, then `ROS_PACKAGE_PATH` and
    /// `AMENT_PREFIX_PATH` from the environment.
    pub fn from_env(extra: Vec<PathBuf>) -> Self {
        PackageResolver {
            search_path: extra,
            ros_package_path: split_paths(std::env::var_os("ROS_PACKAGE_PATH")),
            ament_prefix_path: split_paths(std::env::var_os("AMENT_PREFIX_PATH")),
        }
    }

    /// The folders a package is looked for in, in order, with the depth
    /// below each.
    fn roots(&self, urdf_dir: &Path) -> Vec<(PathBuf, usize)> {
        let mut out: Vec<(PathBuf, usize)> = Vec::new();
        out.extend(self.search_path.iter().map(|p| (p.clone(), MAX_DEPTH)));
        out.extend(self.ros_package_path.iter().map(|p| (p.clone(), MAX_DEPTH)));
        out.extend(self.ament_prefix_path.iter().map(|p| (p.join("share"), 1)));
        let abs = std::fs::canonicalize(urdf_dir).unwrap_or_else(|_| urdf_dir.to_path_buf());
        out.extend(abs.ancestors().map(|p| (p.to_path_buf(), 1)));
        out
    }

    /// The folder of package `name`.
    pub fn find_package(&self, name: &str, urdf_dir: &Path) -> Option<PathBuf> {
        for (root, depth) in self.roots(urdf_dir) {
            if let Some(p) = find_below(&root, name, depth) {
                return Some(p);
            }
        }
        None
    }

    /// The path of a `<mesh filename>` of a URDF in folder `urdf_dir`.
    pub fn resolve(&self, filename: &str, urdf_dir: &Path) -> Result<PathBuf, ResolveError> {
        if let Some(rest) = filename.strip_prefix("package://") {
            let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
            let Some(dir) = self.find_package(package, urdf_dir) else {
                return Err(ResolveError::Package {
                    package: package.into(),
                    searched: self.roots(urdf_dir).into_iter().map(|r| r.0).collect(),
                });
            };
            let p = dir.join(inner);
            return if p.is_file() {
                Ok(p)
            } else {
                Err(ResolveError::Missing { tried: vec![p] })
            };
        }
        let p = match filename.strip_prefix("file://") {
            Some(abs) => PathBuf::from(abs),
            None => {
                let p = PathBuf::from(filename);
                if p.is_absolute() {
                    p
                } else {
                    urdf_dir.join(p)
                }
            }
        };
        if p.is_file() {
            Ok(p)
        } else {
            Err(ResolveError::Missing { tried: vec![p] })
        }
    }
}

/// `root` itself if it is package `name`, else a folder `name` with a
/// `package.xml` at most `depth` levels below `root` (breadth-first,
/// hidden folders skipped).
fn find_below(root: &Path, name: &str, depth: usize) -> Option<PathBuf> {
    let is_pkg = |p: &Path| p.join("package.xml").is_file();
    if root.file_name().is_some_and(|n| n == name) && is_pkg(root) {
        return Some(root.to_path_buf());
    }
    let mut level = vec![root.to_path_buf()];
    for _ in 0..depth {
        let mut next = Vec::new();
        for dir in &level {
            let direct = dir.join(name);
            if is_pkg(&direct) {
                return Some(direct);
            }
            let Ok(rd) = std::fs::read_dir(dir) else {
                continue;
            };
            let mut subs: Vec<PathBuf> = rd
                .filter_map(|e| e.ok())
                .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
                .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
                .map(|e| e.path())
                .collect();
            subs.sort();
            next.extend(subs);
        }
        level = next;
    }
    None
}
