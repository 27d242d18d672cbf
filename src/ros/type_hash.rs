//! ROS 2 type hashes (REP 2011, `RIHS01_<sha256>`), as Jazzy's rosidl
//! computes them and rmw announces them: the SHA-256 of the JSON type
//! description of a type and of every type it references, built from the
//! `.msg` fields (names, type ids, capacities, nested type names; comments,
//! constants and default values do not count).
//!
//! The JSON is `{"type_description": T, "referenced_type_descriptions":
//! [R…]}` with `T = {"type_name": "pkg/msg/Name", "fields": [{"name",
//! "type": {"type_id", "capacity", "string_capacity",
//! "nested_type_name"}}]}`, the references sorted by type name, and
//! Python's default separators (`", "`, `": "`).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use sha2::{Digest, Sha256};

use super::definition::definition_text;

/// One field of a `.msg` file, as rosidl's type description has it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldDescription {
    pub name: String,
    /// rosidl `FieldType` id (1 nested, 2 int8 … 17 string, 21 bounded
    /// string; +48 fixed array, +96 bounded sequence, +144 sequence).
    pub type_id: u32,
    /// Array size or sequence bound, else 0.
    pub capacity: u64,
    /// String bound, else 0.
    pub string_capacity: u64,
    /// `pkg/msg/Name` of a nested type, else empty.
    pub nested_type_name: String,
}

/// Errors of parsing a definition for its type description.
#[derive(Debug, thiserror::Error)]
pub enum TypeHashError {
    #[error("type {0} is not embedded")]
    Unknown(String),
    #[error("{type_name}: cannot parse field line {line:?}")]
    Line { type_name: String, line: String },
}

fn primitive_id(t: &str) -> Option<u32> {
    Some(match t {
        "int8" => 2,
        "uint8" | "char" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

/// `pkg/Name` (or `Name` in `package`) → `pkg/msg/Name`.
fn full_msg_name(t: &str, package: &str) -> String {
    match t.split_once('/') {
        Some((pkg, name)) => match name.rsplit_once('/') {
            Some((_, n)) => format!("{pkg}/msg/{n}"),
            None => format!("{pkg}/msg/{name}"),
        },
        None => format!("{package}/msg/{t}"),
    }
}

/// The fields of one definition text (no dependencies), `package` the
/// package of unqualified nested types.
pub fn parse_fields(
    type_name: &str,
    text: &str,
    package: &str,
) -> Result<Vec<FieldDescription>, TypeHashError> {
    let mut out = Vec::new();
    for raw in text.lines() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let bad = || TypeHashError::Line {
            type_name: type_name.to_string(),
            line: raw.to_string(),
        };
        let mut parts = line.splitn(2, char::is_whitespace);
        let ty = parts.next().ok_or_else(bad)?;
        let rest = parts.next().ok_or_else(bad)?.trim();
        if rest.contains('=') {
            continue; // a constant
        }
        let name = rest.split_whitespace().next().ok_or_else(bad)?;
        let (base, array) = match ty.find('[') {
            Some(i) => (
                &ty[..i],
                Some(ty[i + 1..].strip_suffix(']').ok_or_else(bad)?),
            ),
            None => (ty, None),
        };
        let (increment, capacity) = match array {
            None => (0, 0),
            Some("") => (144, 0),
            Some(b) if b.starts_with("<=") => (96, b[2..].parse().map_err(|_| bad())?),
            Some(n) => (48, n.parse().map_err(|_| bad())?),
        };
        let (type_id, string_capacity, nested) = if let Some(bound) = base.strip_prefix("string<=")
        {
            (21, bound.parse().map_err(|_| bad())?, String::new())
        } else if let Some(id) = primitive_id(base) {
            (id, 0, String::new())
        } else {
            (1, 0, full_msg_name(base, package))
        };
        out.push(FieldDescription {
            name: name.to_string(),
            type_id: increment + type_id,
            capacity,
            string_capacity,
            nested_type_name: nested,
        });
    }
    if out.is_empty() {
        out.push(FieldDescription {
            name: "structure_needs_at_least_one_member".to_string(),
            type_id: 3,
            capacity: 0,
            string_capacity: 0,
            nested_type_name: String::new(),
        });
    }
    Ok(out)
}

fn describe(
    type_name: &str,
    all: &mut BTreeMap<String, Vec<FieldDescription>>,
) -> Result<(), TypeHashError> {
    if all.contains_key(type_name) {
        return Ok(());
    }
    let text =
        definition_text(type_name).ok_or_else(|| TypeHashError::Unknown(type_name.to_string()))?;
    let package = type_name.split('/').next().unwrap_or("");
    let fields = parse_fields(type_name, text, package)?;
    all.insert(type_name.to_string(), fields.clone());
    for f in &fields {
        if !f.nested_type_name.is_empty() {
            describe(&f.nested_type_name, all)?;
        }
    }
    Ok(())
}

fn json_type(out: &mut String, name: &str, fields: &[FieldDescription]) {
    let _ = write!(out, "{{\"type_name\": \"{name}\", \"fields\": [");
    for (i, f) in fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let _ = write!(
            out,
            "{{\"name\": \"{}\", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": \"{}\"}}}}",
            f.name, f.type_id, f.capacity, f.string_capacity, f.nested_type_name
        );
    }
    out.push_str("]}");
}

/// The JSON type description that is hashed (see the module docs).
pub fn type_description_json(type_name: &str) -> Result<String, TypeHashError> {
    let mut all = BTreeMap::new();
    describe(type_name, &mut all)?;
    let mut out = String::from("{\"type_description\": ");
    json_type(&mut out, type_name, &all[type_name]);
    out.push_str(", \"referenced_type_descriptions\": [");
    let mut first = true;
    for (name, fields) in &all {
        if name == type_name {
            continue;
        }
        if !first {
            out.push_str(", ");
        }
        first = false;
        json_type(&mut out, name, fields);
    }
    out.push_str("]}");
    Ok(out)
}

/// `RIHS01_<64 hex digits>` of a type given as `pkg/msg/Name` (or a
/// service/action part, `pkg/srv/Name_Request`, `pkg/action/Name_Goal`).
pub fn type_hash(type_name: &str) -> Result<String, TypeHashError> {
    let json = type_description_json(type_name)?;
    let digest = Sha256::digest(json.as_bytes());
    let mut s = String::from("RIHS01_");
    for b in digest {
        let _ = write!(s, "{b:02x}");
    }
    Ok(s)
}
