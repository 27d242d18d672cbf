//! The network rule: DDS sockets are opened only inside a network namespace
//! whose only interface is the loopback. [`loopback_only`] checks it from
//! inside (`/sys/class/net` lists exactly `lo`, and `lo` is up with
//! multicast); tests, benchmarks and the demo scripts refuse to start any
//! DDS traffic otherwise.

use std::path::Path;

/// Why the current network namespace is not a loopback-only one.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum NetnsError {
    /// Interfaces other than `lo` exist.
    #[error(
        "network interfaces other than lo exist ({0}): run inside \
         `unshare --net` (see the README's network namespace recipe)"
    )]
    OtherInterfaces(String),
    /// `lo` is down or without multicast.
    #[error(
        "lo is {0}: run `ip link set lo up; ip link set lo multicast on` inside the namespace"
    )]
    LoopbackNotReady(String),
    /// `/sys/class/net` could not be read.
    #[error("cannot list {0}")]
    Unreadable(String),
}

/// IFF_UP and IFF_MULTICAST of `/sys/class/net/<if>/flags`.
const IFF_UP: u32 = 0x1;
const IFF_MULTICAST: u32 = 0x1000;

/// Check that only `lo` exists and that it is up with multicast.
pub fn loopback_only() -> Result<(), NetnsError> {
    check_in(Path::new("/sys/class/net"))
}

/// [`loopback_only`] on another sysfs folder (testable).
pub fn check_in(dir: &Path) -> Result<(), NetnsError> {
    let entries =
        std::fs::read_dir(dir).map_err(|_| NetnsError::Unreadable(dir.display().to_string()))?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    if names != ["lo"] {
        return Err(NetnsError::OtherInterfaces(names.join(", ")));
    }
    let flags = std::fs::read_to_string(dir.join("lo/flags"))
        .ok()
        .and_then(|s| u32::from_str_radix(s.trim().trim_start_matches("0x"), 16).ok())
        .ok_or_else(|| NetnsError::Unreadable(dir.join("lo/flags").display().to_string()))?;
    if flags & IFF_UP == 0 {
        return Err(NetnsError::LoopbackNotReady("down".into()));
    }
    if flags & IFF_MULTICAST == 0 {
        return Err(NetnsError::LoopbackNotReady("without multicast".into()));
    }
    Ok(())
}
