//! Task, object and scene ids as validated types: lowercase words of letters and digits joined by
//! single dashes. A value of one of these types is a valid id; which ids exist is the tasks
//! file's business (`Tasks::task`, the reference checks in `validate`).

use std::borrow::Borrow;
use std::fmt;
use std::ops::Deref;

use serde::{Deserialize, Serialize};

/// Whether `id` is an id: `^[a-z0-9]+(-[a-z0-9]+)*$`.
pub fn is_valid_id(id: &str) -> bool {
    id.split('-').all(|w| !w.is_empty() && w.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit()))
}

/// Text that is not an id.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{0}` is not a valid id (lowercase letters and digits in dash-separated words, ^[a-z0-9]+(-[a-z0-9]+)*$)")]
pub struct InvalidId(pub String);

/// One id type: a `String` that is a valid id, serialized as that string (so tasks.yaml and
/// config.json read exactly as before), and read as a `&str` wherever one is wanted.
macro_rules! id_type {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[serde(try_from = "String", into = "String")]
        pub struct $name(String);

        impl $name {
            pub fn new(id: &str) -> Result<Self, InvalidId> {
                Self::try_from(id.to_string())
            }

            pub fn as_str(&self) -> &str {
                &self.0
            }
        }

        impl TryFrom<String> for $name {
            type Error = InvalidId;

            fn try_from(id: String) -> Result<Self, InvalidId> {
                if is_valid_id(&id) {
                    Ok(Self(id))
                } else {
                    Err(InvalidId(id))
                }
            }
        }

        impl From<$name> for String {
            fn from(id: $name) -> String {
                id.0
            }
        }

        impl Deref for $name {
            type Target = str;

            fn deref(&self) -> &str {
                &self.0
            }
        }

        impl Borrow<str> for $name {
            fn borrow(&self) -> &str {
                &self.0
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                // `pad`, not `write_str`: a table's `{:<18}` pads an id as it pads a string.
                f.pad(&self.0)
            }
        }

        impl PartialEq<str> for $name {
            fn eq(&self, other: &str) -> bool {
                self.0 == other
            }
        }

        impl PartialEq<&str> for $name {
            fn eq(&self, other: &&str) -> bool {
                self.0 == *other
            }
        }

        impl PartialEq<String> for $name {
            fn eq(&self, other: &String) -> bool {
                &self.0 == other
            }
        }

        impl PartialEq<$name> for String {
            fn eq(&self, other: &$name) -> bool {
                *self == other.0
            }
        }

        impl PartialEq<$name> for &str {
            fn eq(&self, other: &$name) -> bool {
                *self == other.0
            }
        }
    };
}

id_type!(
    /// A task's id (`safe-open`): tasks.yaml's `tasks[].id`, `run.tasks`, `--tasks`.
    TaskId
);
id_type!(
    /// An object's id (`safe`): `objects[].id` and a task's `object`.
    ObjectId
);
id_type!(
    /// A scene's id (`office`): `scenes[].id` and a task's `scene`.
    SceneId
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids() {
        for ok in ["safe", "safe-open", "drawer-open-pull", "a1-2b"] {
            assert!(is_valid_id(ok), "{ok}");
            assert_eq!(TaskId::new(ok).unwrap().as_str(), ok);
        }
        for bad in ["", "Safe", "safe_open", "-safe", "safe-", "safe--open", "safe open"] {
            assert!(!is_valid_id(bad), "{bad}");
            assert_eq!(ObjectId::new(bad), Err(InvalidId(bad.to_string())));
        }
    }

    #[test]
    fn ids_read_and_write_as_their_strings() {
        let id: SceneId = serde_json::from_str("\"office\"").unwrap();
        assert_eq!(serde_json::to_string(&id).unwrap(), "\"office\"");
        let owned = String::from("office");
        assert!(id == "office" && id == *"office" && id == owned);
        assert!(owned == id, "and the other way round");
        assert_eq!(format!("[{id:<8}]"), "[office  ]", "padded as a string is");
        let e = serde_json::from_str::<TaskId>("\"Safe_Open\"").unwrap_err().to_string();
        assert!(e.contains("`Safe_Open` is not a valid id"), "{e}");
    }
}
