//! The network rule: DDS sockets are opened only inside a network namespace
//! whose only interface is the loopback. [`loopback_only`] checks it from
//! inside: `getifaddrs(3)` (which lists the interfaces of the calling
//! process's own network namespace, unlike `/sys/class/net`, which shows the
//! namespace sysfs was mounted in) must report exactly `lo`, up and with
//! multicast. Tests, benchmarks and the demo scripts refuse to start any DDS
//! traffic otherwise.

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
    /// The interfaces could not be listed.
    #[error("cannot list the network interfaces: {0}")]
    Unreadable(String),
}

/// `IFF_UP` of `<net/if.h>`.
pub const IFF_UP: u32 = 0x1;
/// `IFF_MULTICAST` of `<net/if.h>`.
pub const IFF_MULTICAST: u32 = 0x1000;

/// Check that only `lo` exists in this process's network namespace and
/// that it is up with multicast.
pub fn loopback_only() -> Result<(), NetnsError> {
    check_interfaces(&interfaces()?)
}

/// The interfaces of this process's network namespace with their flags
/// (`getifaddrs`: one entry per interface, addresses merged).
pub fn interfaces() -> Result<Vec<(String, u32)>, NetnsError> {
    let mut head: *mut libc::ifaddrs = std::ptr::null_mut();
    // SAFETY: getifaddrs writes a list head we own and free below.
    if unsafe { libc::getifaddrs(&mut head) } != 0 {
        return Err(NetnsError::Unreadable(
            std::io::Error::last_os_error().to_string(),
        ));
    }
    let mut out: Vec<(String, u32)> = Vec::new();
    let mut p = head;
    while !p.is_null() {
        // SAFETY: p is a node of the list getifaddrs returned; ifa_name is a
        // NUL-terminated string owned by that list.
        let (name, flags, next) = unsafe {
            let ifa = &*p;
            (
                std::ffi::CStr::from_ptr(ifa.ifa_name)
                    .to_string_lossy()
                    .into_owned(),
                ifa.ifa_flags,
                ifa.ifa_next,
            )
        };
        match out.iter_mut().find(|(n, _)| *n == name) {
            Some(e) => e.1 |= flags,
            None => out.push((name, flags)),
        }
        p = next;
    }
    // SAFETY: head came from getifaddrs and is freed once.
    unsafe { libc::freeifaddrs(head) };
    out.sort();
    Ok(out)
}

/// The rule on a given interface list (name, `IFF_*` flags): exactly `lo`,
/// up and with multicast.
pub fn check_interfaces(ifs: &[(String, u32)]) -> Result<(), NetnsError> {
    let names: Vec<&str> = ifs.iter().map(|(n, _)| n.as_str()).collect();
    if names != ["lo"] {
        return Err(NetnsError::OtherInterfaces(names.join(", ")));
    }
    let flags = ifs[0].1;
    if flags & IFF_UP == 0 {
        return Err(NetnsError::LoopbackNotReady("down".into()));
    }
    if flags & IFF_MULTICAST == 0 {
        return Err(NetnsError::LoopbackNotReady("without multicast".into()));
    }
    Ok(())
}
