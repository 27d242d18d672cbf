//! Errors of the hand subsystem: every variant names the file and the URDF
//! element (link, joint, attribute) that is wrong and what was expected.

use std::path::PathBuf;

/// What went wrong loading, posing or simulating a hand.
#[derive(Debug, thiserror::Error)]
pub enum HandError {
    /// The URDF file could not be read.
    #[error("{file}: cannot read the URDF file: {source}")]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Not well-formed XML.
    #[error("{file}: not well-formed XML: {message}")]
    Xml { file: PathBuf, message: String },
    /// A number attribute that does not parse or has the wrong count.
    #[error(
        "{file}:{line}: {element}: attribute `{attribute}` = \"{value}\": expected {expected}"
    )]
    BadNumber {
        file: PathBuf,
        line: u32,
        element: String,
        attribute: String,
        value: String,
        expected: String,
    },
    /// A required attribute or child element is missing.
    #[error("{file}:{line}: {element}: {what}")]
    Missing {
        file: PathBuf,
        line: u32,
        element: String,
        what: String,
    },
    /// A joint type that is not in the URDF specification.
    #[error("{file}:{line}: joint `{joint}`: unknown joint type \"{kind}\" (expected fixed, revolute, continuous or prismatic)")]
    UnknownJointType {
        file: PathBuf,
        line: u32,
        joint: String,
        kind: String,
    },
    /// A URDF joint type this simulator does not model.
    #[error("{file}:{line}: joint `{joint}`: joint type \"{kind}\" is not supported (a hand needs fixed, revolute, continuous or prismatic joints; model a free base as the hand's base pose instead)")]
    UnsupportedJointType {
        file: PathBuf,
        line: u32,
        joint: String,
        kind: String,
    },
    /// Two links or two joints share a name.
    #[error("{file}: two {kind}s are named `{name}`")]
    DuplicateName {
        file: PathBuf,
        kind: &'static str,
        name: String,
    },
    /// A joint names a link that does not exist.
    #[error("{file}: joint `{joint}`: {role} link `{link}` does not exist")]
    UnknownLink {
        file: PathBuf,
        joint: String,
        role: &'static str,
        link: String,
    },
    /// A link is the child of two joints.
    #[error("{file}: link `{link}` is the child of two joints, `{first}` and `{second}` (a URDF is a tree)")]
    TwoParents {
        file: PathBuf,
        link: String,
        first: String,
        second: String,
    },
    /// Every link has a parent: there is no root.
    #[error("{file}: no root link: every link is the child of a joint (the joints form a cycle: {cycle})")]
    NoRoot { file: PathBuf, cycle: String },
    /// More than one link has no parent.
    #[error("{file}: more than one root link: {roots} (every link but one must be the child of a joint)")]
    TwoRoots { file: PathBuf, roots: String },
    /// Joints form a cycle not connected to the root.
    #[error("{file}: the joints {cycle} form a cycle (a URDF is a tree)")]
    Cycle { file: PathBuf, cycle: String },
    /// The robot has no link at all.
    #[error("{file}: the robot has no <link>")]
    NoLinks { file: PathBuf },
    /// `<mimic joint="...">` names a joint that does not exist.
    #[error("{file}: joint `{joint}`: <mimic joint=\"{leader}\">: there is no joint `{leader}`")]
    MimicOfMissingJoint {
        file: PathBuf,
        joint: String,
        leader: String,
    },
    /// A mimic joint whose leader is fixed (it has no position to follow).
    #[error("{file}: joint `{joint}`: <mimic joint=\"{leader}\">: `{leader}` is a fixed joint and has no position")]
    MimicOfFixedJoint {
        file: PathBuf,
        joint: String,
        leader: String,
    },
    /// Mimic joints that follow each other in a circle.
    #[error("{file}: mimic joints follow each other in a cycle: {cycle}")]
    MimicCycle { file: PathBuf, cycle: String },
    /// A value that parses but makes no sense (zero axis, negative radius, lower > upper).
    #[error("{file}: {element}: {what}")]
    Invalid {
        file: PathBuf,
        element: String,
        what: String,
    },
    /// A mesh file that is not found.
    #[error("{file}: link `{link}`: mesh \"{filename}\" not found (looked in: {tried})")]
    MissingMesh {
        file: PathBuf,
        link: String,
        filename: String,
        tried: String,
    },
    /// A `package://NAME/` whose package is not found.
    #[error("{file}: link `{link}`: mesh \"{filename}\": package `{package}` not found (a folder `{package}` with a package.xml under: {searched}; set ROS_PACKAGE_PATH or add --package-path)")]
    MissingPackage {
        file: PathBuf,
        link: String,
        filename: String,
        package: String,
        searched: String,
    },
    /// A mesh file that cannot be read or is not a usable solid.
    #[error("{mesh}: (mesh of link `{link}`): {what}")]
    BadMesh {
        mesh: PathBuf,
        link: String,
        what: String,
    },
    /// What urdf-rs reports for anything the checks above let through.
    #[error("{file}: URDF: {message}")]
    Urdf { file: PathBuf, message: String },
    /// A joint name given on the command line or in inputs that the hand does not have.
    #[error("no joint `{joint}` in hand `{hand}` (joints: {known})")]
    UnknownJoint {
        hand: String,
        joint: String,
        known: String,
    },
    /// A `--joint NAME=VALUE` that does not parse.
    #[error("--joint \"{arg}\": expected NAME=VALUE with VALUE a number (m or rad)")]
    BadJointArg { arg: String },
    /// A joint value given for a joint that has no position.
    #[error("joint `{joint}` is fixed and has no position")]
    FixedJointValue { joint: String },
    /// Writing the output failed.
    #[error("writing the output: {0}")]
    Output(#[source] std::io::Error),
    /// Simulation inputs of the wrong length or an invalid option.
    #[error("{what}")]
    BadInput { what: String },
}
