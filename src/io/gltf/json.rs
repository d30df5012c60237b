//! The document's JSON: parsed within a budget, and read through typed accessors whose errors
//! name the object (`node 3 ('Hips'): rotation must be ...`).

use std::collections::HashSet;

use serde_json::{Map, Value};

use super::error::{bad, labelled, plural, LoadErrorKind, R};
use crate::io::numbers::short;

pub(super) fn parse_json(json: &[u8], warnings: &mut Vec<String>) -> R<Value> {
    if json.starts_with(&[0xEF, 0xBB, 0xBF]) {
        return Err(LoadErrorKind::Json(
            "the JSON starts with a UTF-8 byte order mark, which glTF forbids".into(),
        ));
    }
    let mut end = json.len();
    while end > 0 && json[end - 1] == 0 {
        end -= 1;
    }
    if end < json.len() {
        warnings.push("JSON is padded with NUL bytes instead of spaces".into());
    }
    let json = &json[..end];
    if json.iter().all(u8::is_ascii_whitespace) {
        return Err(LoadErrorKind::Json("the document is empty".into()));
    }
    // counted before parsing: every value costs memory once parsed
    let values = json_values(json);
    if values > MAX_JSON_VALUES {
        return Err(LoadErrorKind::Json(format!(
            "the document has more than {MAX_JSON_VALUES} JSON values (about {values}), the most \
             a rig file may have"
        )));
    }
    let v: Value = serde_json::from_slice(json).map_err(|e| LoadErrorKind::Json(e.to_string()))?;
    if !v.is_object() {
        return Err(bad(format!(
            "the top level of the document is {}, not an object",
            kind_name(&v)
        )));
    }
    Ok(v)
}

/// The most JSON values (objects, arrays, strings, numbers, …) a glTF document may have: about
/// 400 MB once parsed.
pub const MAX_JSON_VALUES: usize = 4_000_000;

/// About how many values a JSON text holds (one per `,`, `:`, `[` and `{` outside strings, so
/// a little more than there are), without parsing it.
fn json_values(json: &[u8]) -> usize {
    let (mut n, mut in_string, mut escaped) = (1usize, false, false);
    for &b in json {
        if in_string {
            if escaped {
                escaped = false;
            } else if b == b'\\' {
                escaped = true;
            } else if b == b'"' {
                in_string = false;
            }
        } else {
            match b {
                b'"' => in_string = true,
                b',' | b':' | b'[' | b'{' => n += 1,
                _ => {}
            }
        }
    }
    n
}

pub(super) fn kind_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// A non-negative integer, also when written as `1.0` or `1e0`.
pub(super) fn as_uint(v: &Value) -> Option<u64> {
    if let Some(u) = v.as_u64() {
        return Some(u);
    }
    let f = v.as_f64()?;
    (f >= 0.0 && f.fract() == 0.0 && f <= 9_007_199_254_740_992.0).then_some(f as u64)
}

/// A JSON object and what error messages call it (`node 3 ('Hips')`).
pub(super) struct Obj<'v> {
    pub(super) map: &'v Map<String, Value>,
    pub(super) what: String,
}

impl<'v> Obj<'v> {
    pub(super) fn get(&self, key: &str) -> Option<&'v Value> {
        self.map.get(key)
    }

    pub(super) fn type_err(&self, key: &str, want: &str, got: &Value) -> LoadErrorKind {
        bad(format!(
            "{}: {key} must be {want}, not {}",
            self.what,
            kind_name(got)
        ))
    }

    pub(super) fn uint(&self, key: &str) -> R<Option<u64>> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => as_uint(v)
                .map(Some)
                .ok_or_else(|| self.type_err(key, "a non-negative integer", v)),
        }
    }

    pub(super) fn req_uint(&self, key: &str) -> R<u64> {
        self.uint(key)?
            .ok_or_else(|| bad(format!("{}: {key} is missing", self.what)))
    }

    pub(super) fn check_index(&self, key: &str, i: u64, len: usize, target: &str) -> R<usize> {
        match usize::try_from(i) {
            Ok(i) if i < len => Ok(i),
            _ => Err(bad(format!(
                "{}: {key} refers to {target} {i}, but the file has {len} {}",
                self.what,
                plural(target)
            ))),
        }
    }

    pub(super) fn index(&self, key: &str, len: usize, target: &str) -> R<Option<usize>> {
        match self.uint(key)? {
            None => Ok(None),
            Some(i) => self.check_index(key, i, len, target).map(Some),
        }
    }

    pub(super) fn req_index(&self, key: &str, len: usize, target: &str) -> R<usize> {
        self.index(key, len, target)?
            .ok_or_else(|| bad(format!("{}: {key} is missing", self.what)))
    }

    pub(super) fn boolean(&self, key: &str) -> R<Option<bool>> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Bool(b)) => Ok(Some(*b)),
            Some(v) => Err(self.type_err(key, "a boolean", v)),
        }
    }

    pub(super) fn string(&self, key: &str) -> R<Option<&'v str>> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.as_str())),
            Some(v) => Err(self.type_err(key, "a string", v)),
        }
    }

    pub(super) fn object(&self, key: &str) -> R<Option<Obj<'v>>> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Object(m)) => Ok(Some(Obj {
                map: m,
                what: format!("{}, {key}", self.what),
            })),
            Some(v) => Err(self.type_err(key, "an object", v)),
        }
    }

    pub(super) fn array(&self, key: &str) -> R<Option<&'v Vec<Value>>> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Array(a)) => {
                if a.is_empty() {
                    Err(bad(format!("{}: {key} is an empty array", self.what)))
                } else {
                    Ok(Some(a))
                }
            }
            Some(v) => Err(self.type_err(key, "an array", v)),
        }
    }

    /// An array of exactly `N` finite numbers within the `f32` range.
    pub(super) fn numbers<const N: usize>(&self, key: &str) -> R<Option<[f64; N]>> {
        let Some(v) = self.get(key) else {
            return Ok(None);
        };
        let arr = match v.as_array() {
            Some(a) if a.len() == N => a,
            _ => {
                return Err(bad(format!(
                    "{}: {key} must be an array of {N} numbers",
                    self.what
                )))
            }
        };
        let mut out = [0.0; N];
        for (k, x) in arr.iter().enumerate() {
            let f = x.as_f64().ok_or_else(|| {
                bad(format!(
                    "{}: {key}[{k}] is {}, not a number",
                    self.what,
                    kind_name(x)
                ))
            })?;
            if !f.is_finite() || f.abs() > f64::from(f32::MAX) {
                return Err(bad(format!(
                    "{}: {key}[{k}] = {} is not a finite float32 value",
                    self.what,
                    short(f)
                )));
            }
            out[k] = f;
        }
        Ok(Some(out))
    }

    /// A non-empty list of distinct indices into a collection of `len`.
    pub(super) fn index_list(&self, key: &str, len: usize, target: &str) -> R<Option<Vec<usize>>> {
        let Some(arr) = self.array(key)? else {
            return Ok(None);
        };
        let mut out = Vec::with_capacity(arr.len());
        let mut seen = HashSet::with_capacity(arr.len());
        for (k, v) in arr.iter().enumerate() {
            let key_k = format!("{key}[{k}]");
            let i = as_uint(v).ok_or_else(|| self.type_err(&key_k, "an index", v))?;
            let i = self.check_index(&key_k, i, len, target)?;
            if !seen.insert(i) {
                return Err(bad(format!(
                    "{}: {key} lists {target} {i} twice",
                    self.what
                )));
            }
            out.push(i);
        }
        Ok(Some(out))
    }
}

/// The objects of a top-level collection; absent = empty. `core` collections (what a rig is
/// made of) must be non-empty arrays of objects; for the others a problem is only a warning.
pub(super) fn collection<'v>(
    root: &'v Map<String, Value>,
    key: &str,
    singular: &str,
    core: bool,
    warnings: &mut Vec<String>,
) -> R<Vec<Obj<'v>>> {
    let Some(v) = root.get(key) else {
        return Ok(Vec::new());
    };
    let problem = |m: String, warnings: &mut Vec<String>| -> R<Vec<Obj<'v>>> {
        if core {
            Err(bad(m))
        } else {
            warnings.push(format!("{m}; ignored"));
            Ok(Vec::new())
        }
    };
    let Some(arr) = v.as_array() else {
        return problem(
            format!("{key} must be an array, not {}", kind_name(v)),
            warnings,
        );
    };
    if arr.is_empty() {
        return problem(format!("{key} is an empty array"), warnings);
    }
    let mut out = Vec::with_capacity(arr.len());
    for (i, item) in arr.iter().enumerate() {
        match item {
            Value::Object(m) => {
                let name = m.get("name").and_then(Value::as_str);
                out.push(Obj {
                    map: m,
                    what: labelled(singular, i, name),
                });
            }
            other => {
                return problem(
                    format!("{singular} {i} must be an object, not {}", kind_name(other)),
                    warnings,
                )
            }
        }
    }
    Ok(out)
}

pub(super) fn check_name(o: &Obj<'_>) -> R<()> {
    o.string("name").map(|_| ())
}
