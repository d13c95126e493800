//! Errors that say where: the file, the line and the entity.

use std::fmt;

/// An entity in the directory section: its DE sequence number and type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EntityRef {
    /// Directory-entry sequence number (odd, 1-based, as written in column
    /// 74-80 of its first D line).
    pub de: usize,
    /// Entity type number.
    pub entity_type: u32,
}

/// A reading error with its location.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct IgesError {
    /// File name (or a label for in-memory data).
    pub file: String,
    /// 1-based line of the file where the problem was found (0 = whole file).
    pub line: usize,
    /// The entity being read, if any.
    pub entity: Option<EntityRef>,
    /// What was wrong.
    pub message: String,
    /// True when the file is valid but uses an entity trusurf does not
    /// read yet (the face using it is skipped with a warning).
    pub unsupported: bool,
}

impl fmt::Display for IgesError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if self.line > 0 {
            write!(f, ":{}", self.line)?;
        }
        if let Some(e) = self.entity {
            write!(f, ": entity DE {} (type {})", e.de, e.entity_type)?;
        }
        write!(f, ": {}", self.message)
    }
}

/// Location context used while reading one file.
#[derive(Clone, Debug)]
pub(crate) struct Ctx<'a> {
    pub file: &'a str,
}

impl Ctx<'_> {
    pub(crate) fn err(
        &self,
        line: usize,
        entity: Option<EntityRef>,
        message: impl Into<String>,
    ) -> IgesError {
        IgesError {
            file: self.file.to_string(),
            line,
            entity,
            message: message.into(),
            unsupported: false,
        }
    }
}
