//! User text shared by every layer (the env's messages as well as the reports'), so that
//! none of them has to reach up into `output` for it.

use serde::Serialize;

/// A value's name as configs write it (its serde name: `patch`, `geodesic`), for user text,
/// where Rust's `{:?}` would print the variant (`Patch`).
pub fn serde_name<T: Serialize>(value: &T) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(_) => String::new(),
    }
}
