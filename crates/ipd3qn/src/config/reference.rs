//! The config reference of the book (`docs/book/reference/config-keys.md`), generated from
//! the config types' doc comments through their JSON schemas (`schemars`), so that it cannot
//! drift from the keys the configs accept: a test compares the file with this output.

use schemars::JsonSchema;
use serde_json::{Map, Value};

/// One row of a section's table.
struct Row {
    key: String,
    kind: String,
    default: String,
    doc: String,
}

/// The whole reference, Markdown.
pub fn config_reference() -> String {
    let mut out = String::from(
        "<!-- Generated from the config types' doc comments by `ipd3qn::config::reference`; \
         the test `the_books_config_reference_is_generated` fails when it is stale. Do not edit. -->\n\n\
         # Config keys\n\n\
         Every key a config file (or `--set key=value`) accepts, per section, with its type, its \
         default when the key is absent, and what it means. A key that is not listed is an error \
         at its `file:line:column`, as is an `[env]` key of another env. How a plan is resolved \
         from the file, the flags and the preset is in [the config chapter](config.md).\n",
    );
    out += "\n## The top level\n\n| key | type | default | meaning |\n|---|---|---|---|\n";
    out += "| `algo` | `\"dqn\"` \\| `\"d3qn\"` \\| `\"pdqn\"` \\| `\"pd2qn\"` \\| `\"pd3qn\"` \\| \
            `\"ipd3qn\"` \\| `\"ipd3qn-n3\"` \\| `\"ipd3qn-qr\"` \\| `\"ipd3qn-n3-qr\"` \\| `\"custom\"` \
            | `\"ipd3qn\"` | The preset that sets the agent's switches (`--algo` wins); `\"custom\"` \
            uses `[agent]`'s switches as written. |\n";
    let env = schema_of::<crate::env::typed::EnvSpec>();
    let defs = env.get("$defs").cloned().unwrap_or_default();
    for variant in env["oneOf"].as_array().into_iter().flatten() {
        let name = variant["properties"]["name"]["const"].as_str().unwrap_or_default();
        section(
            &mut out,
            &format!("[env] with name = \"{name}\""),
            "env",
            variant,
            &defs,
        );
    }
    for (title, prefix, schema) in [
        ("[agent]", "agent", schema_of::<crate::agent::AgentConfig>()),
        ("[presets]", "presets", schema_of::<crate::agent::PresetParams>()),
        ("[train]", "train", schema_of::<super::TrainConfig>()),
        (
            "[convergence]",
            "convergence",
            schema_of::<crate::metrics::Convergence>(),
        ),
    ] {
        let defs = schema.get("$defs").cloned().unwrap_or_default();
        section(&mut out, title, prefix, &schema, &defs);
    }
    out
}

fn schema_of<T: JsonSchema>() -> Value {
    schemars::schema_for!(T).to_value()
}

fn section(out: &mut String, title: &str, prefix: &str, schema: &Value, defs: &Value) {
    let mut rows = Vec::new();
    walk(schema, defs, prefix, "", &mut rows);
    *out += &format!("\n## `{title}`\n\n");
    if let Some(d) = schema.get("description").and_then(Value::as_str) {
        *out += &format!("{}\n\n", prose(d));
    }
    *out += "| key | type | default | meaning |\n|---|---|---|---|\n";
    for r in rows.iter().filter(|r| r.key != format!("{prefix}.name")) {
        *out += &format!("| `{}` | {} | {} | {} |\n", r.key, r.kind, r.default, r.doc);
    }
}

/// A schema with its `$ref` followed and an `Option`'s `null` taken away.
fn resolve<'a>(schema: &'a Value, defs: &'a Value) -> &'a Value {
    if let Some(r) = schema.get("$ref").and_then(Value::as_str) {
        let name = r.trim_start_matches("#/$defs/");
        return resolve(&defs[name], defs);
    }
    if let Some(any) = schema.get("anyOf").and_then(Value::as_array) {
        let not_null: Vec<&Value> = any.iter().filter(|s| s.get("type") != Some(&"null".into())).collect();
        if let [one] = not_null.as_slice() {
            return resolve(one, defs);
        }
    }
    schema
}

/// Appends a row per key under `schema`'s properties (sub-tables recursively).
fn walk(schema: &Value, defs: &Value, prefix: &str, variant: &str, rows: &mut Vec<Row>) {
    let Some(props) = resolve(schema, defs).get("properties").and_then(Value::as_object) else {
        return;
    };
    for (name, field) in props {
        let key = format!("{prefix}.{name}");
        let inner = resolve(field, defs);
        let doc = [field, inner]
            .iter()
            .find_map(|s| s.get("description").and_then(Value::as_str))
            .map(prose)
            .unwrap_or_default();
        let doc = if variant.is_empty() {
            doc
        } else {
            format!("({variant}) {doc}")
        };
        let default = field
            .get("default")
            .map(|d| format!("`{}`", toml_of(d)))
            .unwrap_or_default();
        if inner.get("properties").is_some() {
            rows.push(Row {
                key: key.clone(),
                kind: "table".into(),
                default,
                doc,
            });
            walk(inner, defs, &key, "", rows);
        } else if let Some(tagged) = tagged_variants(inner) {
            let kinds: Vec<String> = tagged.iter().map(|(k, _)| format!("`\"{k}\"`")).collect();
            let kind = format!("table, `kind` = {}", kinds.join(" \\| "));
            rows.push(Row {
                key: key.clone(),
                kind,
                default,
                doc,
            });
            for (k, v) in tagged {
                walk(v, defs, &key, &format!("kind = \"{k}\""), rows);
            }
        } else if inner.get("type") == Some(&"array".into())
            && resolve(&inner["items"], defs).get("properties").is_some()
        {
            rows.push(Row {
                key: key.clone(),
                kind: "array of tables".into(),
                default,
                doc,
            });
            walk(&inner["items"], defs, &format!("{key}[]"), "", rows);
        } else {
            rows.push(Row {
                key,
                kind: type_of(inner, defs),
                default,
                doc,
            });
        }
    }
}

/// The variants of an internally tagged enum (`kind = "..."`), with their schemas.
fn tagged_variants(schema: &Value) -> Option<Vec<(String, &Value)>> {
    let one_of = schema.get("oneOf")?.as_array()?;
    one_of
        .iter()
        .map(|v| Some((v["properties"]["kind"]["const"].as_str()?.to_string(), v)))
        .collect()
}

fn type_of(schema: &Value, defs: &Value) -> String {
    let schema = resolve(schema, defs);
    if let Some(one_of) = schema.get("oneOf").and_then(Value::as_array) {
        let names: Vec<String> = one_of
            .iter()
            .map(|v| match v.get("const") {
                Some(c) => format!("`{}`", toml_of(c)),
                None => type_of(v, defs),
            })
            .collect();
        return names.join(" \\| ");
    }
    if let Some(values) = schema.get("enum").and_then(Value::as_array) {
        let names: Vec<String> = values.iter().map(|c| format!("`{}`", toml_of(c))).collect();
        return names.join(" \\| ");
    }
    let ty = match schema.get("type") {
        Some(Value::Array(types)) => types.iter().filter_map(Value::as_str).find(|t| *t != "null"),
        Some(t) => t.as_str(),
        None => None,
    };
    match ty {
        Some("array") => {
            let n = match (schema.get("minItems"), schema.get("maxItems")) {
                (Some(a), Some(b)) if a == b => format!("{a} x "),
                _ => String::new(),
            };
            format!("array of {n}{}", type_of(&schema["items"], defs))
        }
        Some("number") => "float".into(),
        Some("boolean") => "bool".into(),
        Some(t) => t.into(),
        None => "any".into(),
    }
}

/// A JSON value as it is written in TOML.
fn toml_of(v: &Value) -> String {
    match v {
        Value::Array(items) => format!("[{}]", items.iter().map(toml_of).collect::<Vec<_>>().join(", ")),
        Value::Object(m) => inline_table(m),
        Value::Null => "absent".into(),
        other => other.to_string(),
    }
}

fn inline_table(m: &Map<String, Value>) -> String {
    let parts: Vec<String> = m.iter().map(|(k, v)| format!("{k} = {}", toml_of(v))).collect();
    format!("{{ {} }}", parts.join(", "))
}

/// A doc comment as one table cell: one line, rustdoc's links as plain code, `|` escaped.
fn prose(doc: &str) -> String {
    let one_line = doc.split_whitespace().collect::<Vec<_>>().join(" ");
    one_line.replace("[`", "`").replace("`]", "`").replace('|', "\\|")
}

#[cfg(test)]
mod tests {
    /// The book's config reference is this module's output; regenerate it with
    /// `IPD3QN_BLESS=1 cargo test -p ipd3qn the_books_config_reference`.
    #[test]
    fn the_books_config_reference_is_generated() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/book/reference/config-keys.md");
        let generated = super::config_reference();
        if std::env::var("IPD3QN_BLESS").is_ok_and(|v| v == "1") {
            std::fs::write(&path, &generated).unwrap();
        }
        let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            on_disk == generated,
            "{} is stale: regenerate it with IPD3QN_BLESS=1 cargo test -p ipd3qn the_books_config_reference",
            path.display()
        );
    }

    /// Every key of every env's struct is in the reference, and the reference's `[env]`
    /// sections list no top-level key the env refuses.
    #[test]
    fn the_reference_lists_exactly_the_keys_each_env_reads() {
        let reference = super::config_reference();
        for name in crate::env::EnvName::ALL {
            let title = format!("## `[env] with name = \"{}\"`", name.as_str());
            let section = reference.split(&title).nth(1).expect("a section per env");
            let section = section.split("\n## ").next().unwrap_or_default();
            let listed: std::collections::BTreeSet<&str> = section
                .lines()
                .filter_map(|l| l.strip_prefix("| `env."))
                .filter_map(|l| l.split('`').next())
                .filter(|k| !k.contains('.'))
                .collect();
            let mut reads: std::collections::BTreeSet<&str> = name.keys().into_iter().collect();
            reads.remove("name");
            assert_eq!(listed, reads, "{name}");
        }
    }

    /// Every key says what it means: a field without a doc comment fails here.
    #[test]
    fn every_key_of_the_reference_has_a_meaning() {
        let reference = super::config_reference();
        let bare: Vec<&str> = reference
            .lines()
            .filter(|l| l.starts_with("| `") && l.ends_with("|  |"))
            .collect();
        assert!(bare.is_empty(), "keys without a doc comment:\n{}", bare.join("\n"));
    }
}
