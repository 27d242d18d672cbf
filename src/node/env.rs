//! The ROS 2 environment variables that rcl reads and ros2-client does not:
//! `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE` and the deprecated
//! `ROS_LOCALHOST_ONLY`, resolved as ROS 2 Jazzy does.

use std::net::{IpAddr, Ipv4Addr};

/// How far automatic discovery reaches (`ROS_AUTOMATIC_DISCOVERY_RANGE`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Multicast on every interface (the default, `SUBNET` or
    /// `SYSTEM_DEFAULT`).
    Subnet,
    /// Only this host: multicast and advertised locators on 127.0.0.1.
    Localhost,
    /// No automatic discovery: nothing is advertised and no multicast is
    /// joined (`ROS_STATIC_PEERS` is not supported, so the node is alone).
    Off,
}

/// The resolved DDS settings.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RosEnvironment {
    /// DDS domain (`ROS_DOMAIN_ID`, 0 to 232; default 0).
    pub domain_id: u16,
    /// Discovery range.
    pub range: DiscoveryRange,
}

/// A bad value in one of the variables.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("environment variable {variable}={value:?}: {expected}")]
pub struct RosEnvError {
    /// The variable.
    pub variable: &'static str,
    /// Its value.
    pub value: String,
    /// What was expected.
    pub expected: &'static str,
}

/// Highest domain id: RTPS port mapping with the default port base and
/// gains leaves room for 120 participants per domain up to 232 (the limit
/// rmw documents for Linux).
pub const MAX_DOMAIN_ID: u16 = 232;

impl RosEnvironment {
    /// Resolve from the process environment.
    pub fn from_process() -> Result<Self, RosEnvError> {
        Self::resolve(|name| std::env::var(name).ok())
    }

    /// Resolve from a lookup function (testable). Empty values count as
    /// unset, as in rcutils. `ROS_AUTOMATIC_DISCOVERY_RANGE`, when set,
    /// wins over `ROS_LOCALHOST_ONLY=1` (Jazzy's rule for the deprecated
    /// variable).
    pub fn resolve(get: impl Fn(&str) -> Option<String>) -> Result<Self, RosEnvError> {
        let get = |n: &str| {
            get(n)
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty())
        };
        let domain_id = match get("ROS_DOMAIN_ID") {
            None => 0,
            Some(v) => match v.parse::<u16>() {
                Ok(d) if d <= MAX_DOMAIN_ID => d,
                _ => {
                    return Err(RosEnvError {
                        variable: "ROS_DOMAIN_ID",
                        value: v,
                        expected: "an integer from 0 to 232",
                    })
                }
            },
        };
        let localhost_only = match get("ROS_LOCALHOST_ONLY").as_deref() {
            None | Some("0") => false,
            Some("1") => true,
            Some(v) => {
                return Err(RosEnvError {
                    variable: "ROS_LOCALHOST_ONLY",
                    value: v.to_string(),
                    expected: "0 or 1",
                })
            }
        };
        let range = match get("ROS_AUTOMATIC_DISCOVERY_RANGE").as_deref() {
            None | Some("SYSTEM_DEFAULT") => {
                if localhost_only {
                    DiscoveryRange::Localhost
                } else {
                    DiscoveryRange::Subnet
                }
            }
            Some("SUBNET") => DiscoveryRange::Subnet,
            Some("LOCALHOST") => DiscoveryRange::Localhost,
            Some("OFF") => DiscoveryRange::Off,
            Some(v) => {
                return Err(RosEnvError {
                    variable: "ROS_AUTOMATIC_DISCOVERY_RANGE",
                    value: v.to_string(),
                    expected: "SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT",
                })
            }
        };
        Ok(Self { domain_id, range })
    }

    /// The interface filter for rustdds: `None` = every interface.
    pub fn only_networks(&self) -> Option<Vec<IpAddr>> {
        match self.range {
            DiscoveryRange::Subnet => None,
            DiscoveryRange::Localhost => Some(vec![IpAddr::V4(Ipv4Addr::LOCALHOST)]),
            DiscoveryRange::Off => Some(vec![]),
        }
    }

    /// Whether same-host SPDP announcements to 127.0.0.1 are sent.
    pub fn same_host_loopback(&self) -> bool {
        self.range != DiscoveryRange::Off
    }
}
