//! std_srvs: `Trigger` (`/rheograsp/reset`).

use serde::{Deserialize, Serialize};

use crate::ros::ros_interface;

/// std_srvs/srv/Trigger request. The `.srv` request is empty; rosidl gives
/// every empty structure the member `uint8 structure_needs_at_least_one_member`
/// so that it has a size in C and on the wire (one byte).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerRequest {
    pub structure_needs_at_least_one_member: u8,
}
ros_interface!(TriggerRequest, "std_srvs", "srv", "Trigger_Request");

/// std_srvs/srv/Trigger response.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerResponse {
    pub success: bool,
    pub message: String,
}
ros_interface!(TriggerResponse, "std_srvs", "srv", "Trigger_Response");

/// The ros2-client service type name of std_srvs/srv/Trigger.
pub fn trigger_service_type_name() -> ros2_client::ServiceTypeName {
    ros2_client::ServiceTypeName::new("std_srvs", "Trigger")
}
