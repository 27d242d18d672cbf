//! QoS of every endpoint, set explicitly (ros2-client's own defaults,
//! KeepLast(1) and BestEffort subscriptions, are not ROS 2's).
//!
//! | endpoint | QoS | as in ROS 2 |
//! |---|---|---|
//! | ordinary topics (commands, joint_states, contact and support wrenches, mesh, diagnostics) | reliable, volatile, keep last 10 | `rclcpp::QoS(10)` / `rmw_qos_profile_default` |
//! | `/tf` | reliable, volatile, keep last 100 | tf2_ros `DynamicBroadcasterQoS` |
//! | `/tf_static` | reliable, transient local, keep last 1 | tf2_ros `StaticBroadcasterQoS` |
//! | `/robot_description` | reliable, transient local, keep last 1 | robot_state_publisher |
//! | `/clock` | reliable, volatile, keep last 1 | a reliable writer matches `ClockQoS` (best effort) readers and default readers |
//! | `/rheograsp/nodes` | best effort, volatile, keep last 5 | `rclcpp::SensorDataQoS` (point clouds) |
//! | services, action services and feedback | reliable, volatile, keep last 10 | `rmw_qos_profile_services_default` |
//! | action status | reliable, transient local, keep last 1 | `rcl_action_qos_profile_status_default` |
//!
//! Every reliable writer uses `WhenFull::Fail`: a subscriber that does not
//! acknowledge loses samples, the node never waits for it.

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::QosProfile;

/// Reliable, volatile, keep last `depth`.
pub fn reliable(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// ROS 2 default: reliable, volatile, keep last 10.
pub fn ros_default() -> QosProfile {
    reliable(10)
}

/// Reliable, transient local, keep last 1 (latched).
pub fn latched() -> QosProfile {
    reliable(1).durability(Durability::TransientLocal)
}

/// tf2_ros dynamic broadcaster: reliable, volatile, keep last 100.
pub fn tf() -> QosProfile {
    reliable(100)
}

/// `/clock`: reliable, volatile, keep last 1.
pub fn clock() -> QosProfile {
    reliable(1)
}

/// Sensor data: best effort, volatile, keep last 5.
pub fn sensor_data() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
}

/// Services and action services/feedback: reliable, volatile, keep last 10.
pub fn services() -> QosProfile {
    reliable(10)
}

/// Action status: reliable, transient local, keep last 1.
pub fn action_status() -> QosProfile {
    latched()
}

/// The QoS of an action server's five endpoints.
pub fn action_server() -> ros2_client::action::ActionServerQosPolicies {
    ros2_client::action::ActionServerQosPolicies {
        goal_service: services(),
        result_service: services(),
        cancel_service: services(),
        feedback_publisher: services(),
        status_publisher: action_status(),
    }
}
