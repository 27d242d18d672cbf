//! builtin_interfaces: `Time`, `Duration`.

use serde::{Deserialize, Serialize};

use crate::ros::ros_interface;

const NS_PER_S: i64 = 1_000_000_000;

/// Splits nanoseconds into (sec, nanosec) with nanosec in [0, 1e9) and sec
/// saturated to the i32 range.
fn split_nanos(ns: i64) -> (i32, u32) {
    let sec = ns.div_euclid(NS_PER_S);
    let nanosec = ns.rem_euclid(NS_PER_S) as u32;
    if sec > i32::MAX as i64 {
        (i32::MAX, 999_999_999)
    } else if sec < i32::MIN as i64 {
        (i32::MIN, 0)
    } else {
        (sec as i32, nanosec)
    }
}

/// builtin_interfaces/msg/Time: a point in ROS time.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Time {
    /// Seconds (s), any i32.
    pub sec: i32,
    /// Nanoseconds (ns) in [0, 1e9).
    pub nanosec: u32,
}
ros_interface!(Time, "builtin_interfaces", "msg", "Time");

impl Time {
    /// From nanoseconds since the clock's epoch (saturating at the i32 second range).
    pub fn from_nanos(ns: i64) -> Self {
        let (sec, nanosec) = split_nanos(ns);
        Time { sec, nanosec }
    }
    /// From seconds (s).
    pub fn from_secs_f64(s: f64) -> Self {
        Self::from_nanos((s * 1e9).round() as i64)
    }
    /// Nanoseconds since the epoch.
    pub fn to_nanos(self) -> i64 {
        self.sec as i64 * NS_PER_S + self.nanosec as i64
    }
}

impl From<ros2_client::builtin_interfaces::Time> for Time {
    fn from(t: ros2_client::builtin_interfaces::Time) -> Self {
        Time::from_nanos(t.to_nanos())
    }
}

impl From<Time> for ros2_client::builtin_interfaces::Time {
    fn from(t: Time) -> Self {
        ros2_client::builtin_interfaces::Time::from_nanos(t.to_nanos())
    }
}

/// builtin_interfaces/msg/Duration: a span of ROS time.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Duration {
    /// Seconds (s), any i32.
    pub sec: i32,
    /// Nanoseconds (ns) in [0, 1e9).
    pub nanosec: u32,
}
ros_interface!(Duration, "builtin_interfaces", "msg", "Duration");

impl Duration {
    /// From nanoseconds (saturating at the i32 second range).
    pub fn from_nanos(ns: i64) -> Self {
        let (sec, nanosec) = split_nanos(ns);
        Duration { sec, nanosec }
    }
    /// From seconds (s).
    pub fn from_secs_f64(s: f64) -> Self {
        Self::from_nanos((s * 1e9).round() as i64)
    }
    /// Nanoseconds.
    pub fn to_nanos(self) -> i64 {
        self.sec as i64 * NS_PER_S + self.nanosec as i64
    }
    /// Seconds (s).
    pub fn as_secs_f64(self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}
