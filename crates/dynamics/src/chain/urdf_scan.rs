//! The first, streaming pass over URDF text, before any tree is built: it counts the
//! `<robot>`'s `<link>` and `<joint>` children against [`MAX_URDF_LINKS`] and
//! [`MAX_URDF_JOINTS`], and checks every number that the loader reads:
//!
//! ```text
//! <link>  <inertial> <origin xyz rpy quat_xyzw>  <mass value>  <inertia ixx ixy ixz iyy iyz izz>
//! <joint> <origin xyz rpy quat_xyzw>  <axis xyz>  <limit lower upper effort velocity
//!         acceleration deceleration jerk>  <dynamics damping friction>  <mimic multiplier offset>
//! ```
//!
//! Each attribute must hold exactly the expected count of whitespace-separated decimal numbers
//! (3 for `xyz`/`rpy`, 4 for `quat_xyzw`, 1 otherwise), every one finite. The URDF parser
//! used for the structure silently drops tokens that are not numbers and accepts `nan` and
//! `inf`; this pass is what makes those errors. Nothing here allocates more than the few
//! names it reports.

use crate::{MAX_URDF_JOINTS, MAX_URDF_LINKS, ModelError};
use quick_xml::Reader;
use quick_xml::events::{BytesStart, Event};

/// Where the scanner is: inside which `<robot>` child (and, for links, inside `<inertial>`).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Top {
    Other,
    Link,
    Joint,
}

/// The numeric attributes of one element, by element: `(attribute, count)`.
fn numeric_attributes(
    top: Top,
    in_inertial: bool,
    element: &str,
) -> &'static [(&'static str, usize)] {
    const ORIGIN: &[(&str, usize)] = &[("xyz", 3), ("rpy", 3), ("quat_xyzw", 4)];
    match (top, in_inertial, element) {
        (Top::Link, true, "origin") | (Top::Joint, false, "origin") => ORIGIN,
        (Top::Link, true, "mass") => &[("value", 1)],
        (Top::Link, true, "inertia") => &[
            ("ixx", 1),
            ("ixy", 1),
            ("ixz", 1),
            ("iyy", 1),
            ("iyz", 1),
            ("izz", 1),
        ],
        (Top::Joint, false, "axis") => &[("xyz", 3)],
        (Top::Joint, false, "limit") => &[
            ("lower", 1),
            ("upper", 1),
            ("effort", 1),
            ("velocity", 1),
            ("acceleration", 1),
            ("deceleration", 1),
            ("jerk", 1),
        ],
        (Top::Joint, false, "dynamics") => &[("damping", 1), ("friction", 1)],
        (Top::Joint, false, "mimic") => &[("multiplier", 1), ("offset", 1)],
        _ => &[],
    }
}

/// At most this many characters of an offending value are quoted in a message.
const QUOTE: usize = 80;

fn quoted(v: &str) -> String {
    if v.chars().count() > QUOTE {
        let head: String = v.chars().take(QUOTE).collect();
        format!("{head}...")
    } else {
        v.to_string()
    }
}

/// Why `value` is not `count` finite numbers, or `None` if it is.
pub(crate) fn number_problem(value: &str, count: usize) -> Option<String> {
    let mut found = 0;
    for tok in value.split_whitespace() {
        found += 1;
        match tok.parse::<f64>() {
            Ok(x) if x.is_finite() => {}
            Ok(_) => return Some(format!("`{}` is not finite", quoted(tok))),
            Err(_) => return Some(format!("`{}` is not a number", quoted(tok))),
        }
    }
    if found != count {
        let what = if count == 1 {
            "one number".to_string()
        } else {
            format!("{count} numbers separated by spaces")
        };
        return Some(format!("expected {what}, found {found}"));
    }
    None
}

/// 1-based line of byte offset `pos` in `text`.
fn line_of(text: &str, pos: usize) -> usize {
    let pos = pos.min(text.len());
    text.as_bytes()[..pos]
        .iter()
        .filter(|b| **b == b'\n')
        .count()
        + 1
}

fn name_attr(e: &BytesStart<'_>) -> String {
    e.try_get_attribute("name")
        .ok()
        .flatten()
        .and_then(|a| a.unescape_value().ok().map(|v| v.into_owned()))
        .unwrap_or_default()
}

/// Counts links and joints and checks every number the loader reads (see the module docs).
pub(crate) fn scan(text: &str, source: &str) -> Result<(), ModelError> {
    let xml = |pos: u64, message: String| ModelError::Xml {
        source_name: source.to_string(),
        message: format!("line {}: {message}", line_of(text, pos as usize)),
    };
    let mut reader = Reader::from_str(text);
    let mut depth = 0usize;
    let (mut links, mut joints) = (0usize, 0usize);
    let mut top = Top::Other;
    let mut top_name = String::new();
    let mut in_inertial = false;
    loop {
        let event = reader
            .read_event()
            .map_err(|e| xml(reader.error_position(), e.to_string()))?;
        let (e, empty) = match event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(_) => {
                depth = depth.saturating_sub(1);
                match depth {
                    0 | 1 => (top, in_inertial) = (Top::Other, false),
                    2 => in_inertial = false,
                    _ => {}
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let local = e.local_name();
        let name = std::str::from_utf8(local.as_ref()).unwrap_or("");
        match depth {
            1 => {
                (top, in_inertial) = (Top::Other, false);
                if name == "link" {
                    links += 1;
                    top = Top::Link;
                    top_name = name_attr(&e);
                } else if name == "joint" {
                    joints += 1;
                    top = Top::Joint;
                    top_name = name_attr(&e);
                }
            }
            2 if top == Top::Link && name == "inertial" => in_inertial = !empty,
            2 | 3 => {
                let wanted = if (depth == 3) == in_inertial {
                    numeric_attributes(top, in_inertial, name)
                } else {
                    &[]
                };
                for (attr, count) in wanted {
                    let Some(a) = e
                        .try_get_attribute(attr)
                        .map_err(|err| xml(reader.buffer_position(), err.to_string()))?
                    else {
                        continue;
                    };
                    let value = a
                        .unescape_value()
                        .map_err(|err| xml(reader.buffer_position(), err.to_string()))?;
                    if let Some(why) = number_problem(&value, *count) {
                        let kind = if top == Top::Link { "link" } else { "joint" };
                        let path = if in_inertial {
                            format!("<inertial><{name} {attr}>")
                        } else {
                            format!("<{name} {attr}>")
                        };
                        return Err(ModelError::BadNumber {
                            source_name: source.to_string(),
                            element: format!("{kind} \"{top_name}\" {path}"),
                            value: quoted(&value),
                            why,
                        });
                    }
                }
            }
            _ => {}
        }
        if !empty {
            depth += 1;
        }
    }
    for (what, count, limit) in [
        ("link", links, MAX_URDF_LINKS),
        ("joint", joints, MAX_URDF_JOINTS),
    ] {
        if count > limit {
            return Err(ModelError::TooManyElements {
                source_name: source.to_string(),
                element: what,
                count,
                limit,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::number_problem;

    #[test]
    fn numbers_are_counted_and_must_be_finite() {
        assert_eq!(number_problem("0 1.5 -2e-3", 3), None);
        assert_eq!(number_problem("  7  ", 1), None);
        assert_eq!(
            number_problem("0 nan 0", 3).as_deref(),
            Some("`nan` is not finite")
        );
        assert_eq!(
            number_problem("1e999", 1).as_deref(),
            Some("`1e999` is not finite")
        );
        assert_eq!(
            number_problem("0 0 x 1", 3).as_deref(),
            Some("`x` is not a number")
        );
        assert_eq!(
            number_problem("0 0", 3).as_deref(),
            Some("expected 3 numbers separated by spaces, found 2")
        );
        assert_eq!(
            number_problem("", 1).as_deref(),
            Some("expected one number, found 0")
        );
    }
}
