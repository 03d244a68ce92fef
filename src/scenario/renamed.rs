//! Fields that were renamed or removed: a file that still uses one is told what replaced it
//! instead of only "unknown field". One table, oldest first; a rename stays here for good.

/// What became of a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Change {
    /// Renamed to this field path; the note says whether its meaning changed.
    Renamed {
        to: &'static str,
        note: &'static str,
    },
    /// Removed; the note says what to use instead.
    Removed { note: &'static str },
}

/// Old field path → what became of it.
pub const CHANGED: &[(&str, Change)] = &[(
    "setup.contact_skin",
    Change::Renamed {
        to: "setup.contact_margin",
        note: "same meaning and unit: rapier's contact margin of pads and box (m); the compliant pad layer is `setup.skin_thickness`",
    },
)];

/// What became of field `path`, if it is a changed one.
pub fn lookup(path: &str) -> Option<Change> {
    CHANGED.iter().find(|(p, _)| *p == path).map(|(_, c)| *c)
}

/// The message for an unknown field `path` (deserializer message `msg`) that was renamed or
/// removed: ``was renamed `setup.contact_margin` (…)``; None for any other error.
pub fn message(path: &str, msg: &str) -> Option<String> {
    if !msg.starts_with("unknown field") {
        return None;
    }
    Some(match lookup(path)? {
        Change::Renamed { to, note } => format!("was renamed `{to}` ({note}): rename it"),
        Change::Removed { note } => format!("was removed ({note}): delete it"),
    })
}
