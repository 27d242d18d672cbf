//! `rheograsp hand FILE [--joint NAME=VALUE ...] [--package-path DIR ...]`:
//! loads a URDF and prints the posed hand as JSON ([`super::json`]).

use std::path::PathBuf;

use super::error::HandError;
use super::load::{load_urdf_file, LoadOptions};
use super::resolve::PackageResolver;

/// Arguments of `rheograsp hand`.
#[derive(Debug, Clone, clap::Args)]
pub struct HandArgs {
    /// URDF file of the hand.
    pub file: PathBuf,
    /// Joint value NAME=VALUE (m for prismatic, rad for revolute joints);
    /// repeat for several joints. Joints not given sit at 0 clamped to
    /// their limits; values outside the limits are clamped with a warning.
    #[arg(long = "joint", value_name = "NAME=VALUE")]
    pub joints: Vec<String>,
    /// Extra folder to look for `package://` packages in (before
    /// ROS_PACKAGE_PATH and AMENT_PREFIX_PATH); repeatable.
    #[arg(long = "package-path", value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
}

/// Parses `NAME=VALUE`.
pub fn parse_joint_arg(arg: &str) -> Result<(String, f64), HandError> {
    let bad = || HandError::BadJointArg { arg: arg.into() };
    let (name, value) = arg.split_once('=').ok_or_else(bad)?;
    let v: f64 = value.trim().parse().map_err(|_| bad())?;
    if name.trim().is_empty() || !v.is_finite() {
        return Err(bad());
    }
    Ok((name.trim().to_string(), v))
}

/// The JSON text `rheograsp hand` prints, and the warnings it writes to
/// stderr (clamped values).
pub fn hand_report(args: &HandArgs) -> Result<(String, Vec<String>), HandError> {
    let given = args
        .joints
        .iter()
        .map(|a| parse_joint_arg(a))
        .collect::<Result<Vec<_>, _>>()?;
    let options = LoadOptions {
        packages: PackageResolver::from_env(args.package_path.clone()),
    };
    let model = load_urdf_file(&args.file, &options)?;
    let (q, clamped) = model.joint_positions(&given)?;
    let warnings = clamped
        .iter()
        .map(|c| {
            let j = &model.joints[model.joint_index(&c.joint).unwrap_or(0)];
            if j.mimic.is_some() {
                format!(
                    "warning: joint `{}` is a mimic joint; its value follows its leader: {} used instead of the given {}",
                    c.joint, c.used, c.given
                )
            } else {
                format!(
                    "warning: joint `{}` = {} is outside its limits [{}, {}]; clamped to {}",
                    c.joint,
                    c.given,
                    j.limits.map_or(f64::NEG_INFINITY, |l| l.lower),
                    j.limits.map_or(f64::INFINITY, |l| l.upper),
                    c.used
                )
            }
        })
        .collect();
    let json = serde_json::to_string_pretty(&super::json::hand_json(&model, &q))
        .expect("hand JSON has no maps with non-string keys");
    Ok((json, warnings))
}

/// Runs `rheograsp hand`: JSON on stdout, warnings on stderr.
pub fn run_hand(args: &HandArgs) -> Result<(), HandError> {
    let (json, warnings) = hand_report(args)?;
    for w in warnings {
        eprintln!("{w}");
    }
    use std::io::Write;
    writeln!(std::io::stdout().lock(), "{json}").map_err(HandError::Output)
}
