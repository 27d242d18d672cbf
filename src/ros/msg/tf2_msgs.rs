//! tf2_msgs: `TFMessage` (`/tf`, `/tf_static`).

use serde::{Deserialize, Serialize};

use super::geometry_msgs::TransformStamped;
use crate::ros::ros_interface;

/// tf2_msgs/msg/TFMessage.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    pub transforms: Vec<TransformStamped>,
}
ros_interface!(TFMessage, "tf2_msgs", "msg", "TFMessage");
