//! The `key=value` fields of a version 2 line (S-KEYS): a surface's keys after its
//! numbers, or a directive line of its own (S-ENCLOSURE).

use super::error::{quote, SceneError};
use super::lines::{Location, TextLine};
use super::model::MAX_NAME_BYTES;
use super::number::{ends_field, hint_for, parse_number};
use super::thermal::Condition;

/// The keys of a segment line (S-KEYS), in canonical order.
pub(crate) const SURFACE_KEYS: [&str; 7] = [
    "name",
    "emission",
    "reflectance",
    "emissivity",
    "T",
    "q",
    "combine",
];
/// The keys of a directive line (S-ENCLOSURE, S-SURROUNDINGS): a line of its own, no
/// numbers.
pub(crate) const DIRECTIVE_KEYS: [&str; 2] = ["enclosure", "surroundings"];

/// A surface's keys as read from its line (names unresolved).
pub(super) struct SurfaceKeys {
    pub(super) name: Option<String>,
    pub(super) name_column: usize,
    pub(super) emission: f64,
    /// Where `emission=` is, for S-FLUX (`None` without the key).
    pub(super) emission_field: Option<EmissionField>,
    pub(super) reflectance: f64,
    pub(super) combine: Option<(String, usize)>,
    /// `T=` or `q=` (S-THERMAL) and where its field is.
    pub(super) condition: Option<(Condition, Location)>,
}

/// What a directive line says (S-ENCLOSURE, S-SURROUNDINGS), each value with the
/// column of its field.
pub(super) struct Directive {
    pub(super) enclosure: Option<(bool, usize)>,
    pub(super) surroundings: Option<(f64, usize)>,
}

/// The `emission=` field of a surface, as written, for S-FLUX's message.
#[derive(Clone)]
pub(super) struct EmissionField {
    pub(super) at: Location,
    pub(super) field: usize,
    pub(super) text: String,
}

/// One `key=value` field: byte range of the field and of its value, its number on the
/// line.
struct KeyValue<'a> {
    start: usize,
    field: usize,
    key: &'a str,
    value: &'a str,
}

/// Split the key=value fields that start at byte `from` (S-KEYS); `before` fields
/// precede them on the line. Checks the shape of each field, not the keys.
fn key_fields<'a>(
    ctx: &TextLine<'a>,
    from: usize,
    before: usize,
) -> Result<Vec<KeyValue<'a>>, SceneError> {
    let line = ctx.text;
    let bytes = line.as_bytes();
    let mut out = Vec::new();
    let mut i = from;
    let mut field = before;
    loop {
        match bytes.get(i) {
            None => break,
            Some(b' ' | b'\t') => i += 1,
            Some(b'#') => break,
            Some(_) => {
                let start = i;
                while !ends_field(bytes.get(i)) {
                    i += 1;
                }
                field += 1;
                let text = line.get(start..i).unwrap_or_default();
                let bad = |what| SceneError::KeyField {
                    at: ctx.at(start),
                    field,
                    text: quote(text),
                    what,
                };
                let Some((key, value)) = text.split_once('=') else {
                    return Err(bad(
                        "not key=value: numbers come first on the line, key=value fields after",
                    ));
                };
                if key.is_empty() {
                    return Err(bad("no key before '='"));
                }
                if value.is_empty() {
                    return Err(bad("no value after '='"));
                }
                out.push(KeyValue {
                    start,
                    field,
                    key,
                    value,
                });
            }
        }
    }
    Ok(out)
}

/// The static spelling of a known key (for messages), or an unknown-key error.
fn known_key(ctx: &TextLine, kv: &KeyValue) -> Result<&'static str, SceneError> {
    SURFACE_KEYS
        .iter()
        .chain(DIRECTIVE_KEYS.iter())
        .find(|k| **k == kv.key)
        .copied()
        .ok_or_else(|| SceneError::UnknownKey {
            at: ctx.at(kv.start),
            field: kv.field,
            key: quote(kv.key),
            known: "name, emission, reflectance, emissivity, T, q, combine; enclosure and \
                    surroundings on a line of their own",
        })
}

/// A key's value as a number of the S-NUM grammar, finite.
fn key_number(ctx: &TextLine, kv: &KeyValue, key: &'static str) -> Result<f64, SceneError> {
    let at = ctx.at(kv.start);
    match parse_number(kv.value) {
        None => Err(SceneError::NotANumber {
            at,
            field: kv.field,
            name: key,
            text: quote(kv.value),
            hint: hint_for(kv.value),
        }),
        Some(x) if x.is_infinite() => Err(SceneError::Overflow {
            at,
            field: kv.field,
            name: key,
            text: quote(kv.value),
        }),
        // -0 is 0 (S-NUM values are compared and written canonically).
        Some(x) => Ok(if x == 0.0 { 0.0 } else { x }),
    }
}

/// S-NAME: a surface name (for `name=` and `combine=`).
fn key_name(ctx: &TextLine, kv: &KeyValue, key: &'static str) -> Result<String, SceneError> {
    let why = if kv.value.len() > MAX_NAME_BYTES {
        Some("longer than 256 bytes")
    } else if kv.value.contains('=') {
        Some("'=' is not allowed in a name")
    } else if kv.value.chars().any(char::is_control) {
        Some("control characters are not allowed in a name")
    } else {
        None
    };
    match why {
        Some(why) => Err(SceneError::BadName {
            at: ctx.at(kv.start),
            field: kv.field,
            key,
            text: quote(kv.value),
            why,
        }),
        None => Ok(kv.value.to_string()),
    }
}

/// Refuse a key seen before on the line.
fn check_duplicate(
    ctx: &TextLine,
    seen: &mut Vec<(&'static str, usize)>,
    kv: &KeyValue,
    key: &'static str,
) -> Result<(), SceneError> {
    if let Some(&(_, first)) = seen.iter().find(|(k, _)| *k == key) {
        return Err(SceneError::DuplicateKey {
            at: ctx.at(kv.start),
            field: kv.field,
            key,
            first_column: ctx.column(first),
        });
    }
    seen.push((key, kv.start));
    Ok(())
}

/// The key=value fields of a segment line (S-KEYS, S-SURFACE).
pub(super) fn surface_keys(
    ctx: &TextLine,
    from: usize,
    before: usize,
) -> Result<SurfaceKeys, SceneError> {
    let fields = key_fields(ctx, from, before)?;
    let mut keys = SurfaceKeys {
        name: None,
        name_column: ctx.column(from),
        emission: 0.0,
        emission_field: None,
        reflectance: 0.0,
        combine: None,
        condition: None,
    };
    let mut seen: Vec<(&'static str, usize)> = Vec::new();
    for kv in &fields {
        let key = known_key(ctx, kv)?;
        check_duplicate(ctx, &mut seen, kv, key)?;
        let out_of_range = |range| SceneError::KeyOutOfRange {
            at: ctx.at(kv.start),
            field: kv.field,
            key,
            text: quote(kv.value),
            range,
        };
        let conflict = |other| SceneError::ConflictingKeys {
            at: ctx.at(kv.start),
            field: kv.field,
            key,
            other,
        };
        match key {
            "name" => {
                keys.name = Some(key_name(ctx, kv, key)?);
                keys.name_column = ctx.column(kv.start);
            }
            "emission" => {
                thermal_conflict(ctx, kv, key, &seen, &["T", "q"])?;
                let e = key_number(ctx, kv, key)?;
                if e < 0.0 {
                    return Err(out_of_range("[0, ∞) (emission is a flux per unit length)"));
                }
                keys.emission = e;
                keys.emission_field = Some(EmissionField {
                    at: ctx.at(kv.start),
                    field: kv.field,
                    text: quote(kv.value),
                });
            }
            "reflectance" => {
                if seen.iter().any(|(k, _)| *k == "emissivity") {
                    return Err(conflict("emissivity"));
                }
                let r = key_number(ctx, kv, key)?;
                if !(0.0..1.0).contains(&r) {
                    return Err(out_of_range("[0, 1) (a surface must absorb some light)"));
                }
                keys.reflectance = r;
            }
            "emissivity" => {
                if seen.iter().any(|(k, _)| *k == "reflectance") {
                    return Err(conflict("reflectance"));
                }
                let e = key_number(ctx, kv, key)?;
                if !(e > 0.0 && e <= 1.0) {
                    return Err(out_of_range("(0, 1]"));
                }
                // Kirchhoff for an opaque grey surface; 1 - e is exact for e >= 0.5.
                // Below 2^-54, 1 - e rounds to 1: a reflectance the reader refuses, so
                // the emissivity that gives it is refused here, as written.
                let r = 1.0 - e;
                if r >= 1.0 {
                    return Err(out_of_range(
                        "(2^-54, 1] (at or below 2^-54 ≈ 5.55e-17 the reflectance 1 - e \
                         rounds to 1: a surface must absorb some light)",
                    ));
                }
                keys.reflectance = r;
            }
            "combine" => {
                keys.combine = Some((key_name(ctx, kv, key)?, ctx.column(kv.start)));
            }
            "T" | "q" => {
                keys.condition = Some((thermal_key(ctx, kv, key, &seen)?, ctx.at(kv.start)));
            }
            _ => {
                return Err(SceneError::MisplacedKey {
                    at: ctx.at(kv.start),
                    field: kv.field,
                    key,
                    what: "is a file-level directive: put it on a line of its own",
                })
            }
        }
    }
    Ok(keys)
}

/// S-THERMAL: the value of a `T=` or `q=` field, refused when the line already gave
/// the other condition or an emission.
fn thermal_key(
    ctx: &TextLine,
    kv: &KeyValue,
    key: &'static str,
    seen: &[(&'static str, usize)],
) -> Result<Condition, SceneError> {
    thermal_conflict(ctx, kv, key, seen, &["T", "q", "emission"])?;
    let x = key_number(ctx, kv, key)?;
    let c = if key == "T" {
        Condition::Temperature(x)
    } else {
        Condition::Flux(x)
    };
    match c.out_of_range() {
        Some(range) => Err(SceneError::KeyOutOfRange {
            at: ctx.at(kv.start),
            field: kv.field,
            key,
            text: quote(kv.value),
            range,
        }),
        None => Ok(c),
    }
}

/// S-THERMAL: one condition per surface, and no `emission=` beside it (the thermal
/// emission is ε σ T⁴). `others` are the keys that conflict with `key`.
fn thermal_conflict(
    ctx: &TextLine,
    kv: &KeyValue,
    key: &'static str,
    seen: &[(&'static str, usize)],
    others: &[&'static str],
) -> Result<(), SceneError> {
    let Some(&(other, _)) = seen.iter().find(|(k, _)| *k != key && others.contains(k)) else {
        return Ok(());
    };
    let why = if other == "emission" || key == "emission" {
        "a surface with a thermal condition emits ε σ T⁴: emission= is for the lighting \
         solve, give one or the other"
    } else {
        "a surface has one thermal condition, a temperature T= or a net flux q=: give one"
    };
    Err(SceneError::ThermalConflict {
        at: ctx.at(kv.start),
        field: kv.field,
        key,
        other,
        why,
    })
}

/// A line of key=value fields only (S-ENCLOSURE, S-SURROUNDINGS).
pub(super) fn directive(ctx: &TextLine, from: usize) -> Result<Directive, SceneError> {
    let fields = key_fields(ctx, from, 0)?;
    let mut out = Directive {
        enclosure: None,
        surroundings: None,
    };
    let mut seen: Vec<(&'static str, usize)> = Vec::new();
    for kv in &fields {
        let key = known_key(ctx, kv)?;
        check_duplicate(ctx, &mut seen, kv, key)?;
        let out_of_range = |range| SceneError::KeyOutOfRange {
            at: ctx.at(kv.start),
            field: kv.field,
            key,
            text: quote(kv.value),
            range,
        };
        match key {
            "enclosure" => {
                let v = match kv.value {
                    "0" => false,
                    "1" => true,
                    _ => return Err(out_of_range("{0, 1}")),
                };
                out.enclosure = Some((v, ctx.column(kv.start)));
            }
            "surroundings" => {
                let t = key_number(ctx, kv, key)?;
                if Condition::Temperature(t).out_of_range().is_some() {
                    return Err(out_of_range("[0, 1e70] (a temperature in kelvin)"));
                }
                out.surroundings = Some((t, ctx.column(kv.start)));
            }
            _ => {
                return Err(SceneError::MisplacedKey {
                    at: ctx.at(kv.start),
                    field: kv.field,
                    key,
                    what: "belongs on a segment line, after x0 y0 x1 y1",
                })
            }
        }
    }
    Ok(out)
}
