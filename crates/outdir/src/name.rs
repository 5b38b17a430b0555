//! Names that become file or directory names (a scenario's or a sweep's name).

/// The suggested bound for [`portable_name`].
pub const NAME_MAX: usize = 100;

/// Which rule of [`portable_name`] a name breaks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NameRule {
    /// The name is empty.
    Empty,
    /// The name is `.` or `..`.
    Dots,
    /// The name is longer than the bound.
    TooLong {
        /// Its length in bytes.
        len: usize,
        /// The bound.
        max: usize,
    },
    /// A character outside `[A-Za-z0-9._-]`.
    BadChar {
        /// The character.
        ch: char,
        /// Its byte offset.
        at: usize,
    },
    /// The name starts with `.` (hidden) or `-` (read as an option by other tools).
    Leading(char),
}

impl std::fmt::Display for NameRule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NameRule::Empty => write!(f, "it is empty"),
            NameRule::Dots => write!(f, "`.` and `..` are not names"),
            NameRule::TooLong { len, max } => {
                write!(f, "it is {len} bytes long, more than {max}")
            }
            NameRule::BadChar { ch, at } => {
                write!(f, "{ch:?} at byte {at} is not one of A-Z a-z 0-9 . _ -")
            }
            NameRule::Leading(c) => write!(f, "it starts with `{c}`"),
        }
    }
}

/// A name that cannot become a directory name, the rule it breaks and a sanitised
/// alternative.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{name}` cannot be used as a file name: {rule}; use a plain name such as `{suggestion}`")]
pub struct NameError {
    /// The name as given.
    pub name: String,
    /// The first rule it breaks.
    pub rule: NameRule,
    /// `name` with every other character replaced by `_`, leading `.`/`-` removed, cut to
    /// the bound (`output` if nothing is left); it passes [`portable_name`] when `max_len >= 6`
    /// or when it is not empty.
    pub suggestion: String,
}

/// Checks that `name` is a plain, bounded, portable file name: 1 to `max_len` bytes of
/// `[A-Za-z0-9._-]` (the POSIX portable file-name set), not `.` or `..`, not starting with
/// `.` or `-`.
pub fn portable_name(name: &str, max_len: usize) -> Result<(), NameError> {
    let rule = if name.is_empty() {
        Some(NameRule::Empty)
    } else if name == "." || name == ".." {
        Some(NameRule::Dots)
    } else if let Some((at, ch)) = name
        .char_indices()
        .find(|&(_, c)| !(c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-')))
    {
        Some(NameRule::BadChar { ch, at })
    } else if name.len() > max_len {
        Some(NameRule::TooLong {
            len: name.len(),
            max: max_len,
        })
    } else {
        name.chars()
            .next()
            .filter(|c| matches!(c, '.' | '-'))
            .map(NameRule::Leading)
    };
    match rule {
        None => Ok(()),
        Some(rule) => Err(NameError {
            name: name.to_string(),
            rule,
            suggestion: sanitise(name, max_len),
        }),
    }
}

/// The suggestion of [`NameError`].
fn sanitise(name: &str, max_len: usize) -> String {
    let mapped: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect();
    let mut s = mapped.trim_start_matches(['.', '-']).to_string();
    s.truncate(max_len);
    if s.is_empty() {
        s = "output".to_string();
        s.truncate(max_len);
    }
    s
}
