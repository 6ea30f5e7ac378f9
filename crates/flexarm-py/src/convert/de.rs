//! Plain Python (dicts, lists, numbers, strings) → any serde `Deserialize` value of the
//! core: the scenario schema, its plant section (`ArmParams` keywords).
//!
//! A small serde `Deserializer` over Python objects. It keeps no defaults (missing
//! keys take the core's `Default` impls through `#[serde(default)]`) and is strict
//! about types, which pythonize is not (it reads `True` as 1.0 and any truthy object
//! as a bool): a number is an `int` or `float` but not a `bool`, an integer is an
//! `int`, a bool is a `bool`, a string a `str`, a sequence a `list`/`tuple` (or a
//! numpy array), a section a `dict`; numpy scalars count as their Python value. Every
//! value carries its dotted path (`controller.observer.g`, `q0[2]`), so the errors
//! name the field as the user wrote it:
//! * wrong type or `None` where a value is required → `TypeError` naming the path and
//!   the expected type;
//! * wrong length of a fixed-size field → `ShapeError`;
//! * unknown key, or an integer beyond the field's range (no `OverflowError`) →
//!   `ParameterError`.

use std::fmt;

use flexarm_core::FlexError;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde::de::{self, DeserializeSeed, IntoDeserializer, Visitor};
use serde::Deserialize;

use crate::errors::to_py;

/// Where a value sits in the scenario: a linked list of segments, rendered only for errors.
#[derive(Clone, Copy)]
enum Path<'a> {
    Root,
    Key(&'a Path<'a>, &'a str),
    Index(&'a Path<'a>, usize),
}

impl fmt::Display for Path<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Path::Root => Ok(()),
            Path::Key(Path::Root, k) => f.write_str(k),
            Path::Key(p, k) => write!(f, "{p}.{k}"),
            Path::Index(p, i) => write!(f, "{p}[{i}]"),
        }
    }
}

#[derive(Debug)]
enum Kind {
    /// Wrong Python type: (expected, got).
    Type(String, String),
    /// Wrong length: (got, expected).
    Shape(usize, usize),
    /// Out of range or unknown: (value, allowed).
    Value(String, String),
    /// An exception raised while reading the object.
    Python(PyErr),
    /// A message from serde.
    Other(String),
}

/// A conversion error; `path` is filled in by the innermost value that knows it.
#[derive(Debug)]
pub(crate) struct DeError {
    path: Option<String>,
    kind: Kind,
}

impl DeError {
    fn new(kind: Kind) -> Self {
        DeError { path: None, kind }
    }

    fn at(mut self, path: &Path<'_>) -> Self {
        if self.path.is_none() {
            self.path = Some(path.to_string());
        }
        self
    }

    /// The Python exception: `TypeError`, `ShapeError` or `ParameterError`.
    pub(crate) fn into_py(self) -> PyErr {
        let path = self.path.filter(|p| !p.is_empty()).unwrap_or_else(|| "scenario".into());
        match self.kind {
            Kind::Type(want, got) => PyTypeError::new_err(format!("`{path}` must be {want}, got {got}")),
            Kind::Shape(got, want) => to_py(FlexError::shape(path, format!("({got},)"), format!("({want},)"))),
            Kind::Value(value, allowed) => to_py(FlexError::param(path, value, allowed)),
            Kind::Python(e) => e,
            Kind::Other(msg) => to_py(FlexError::param(path, "?", msg)),
        }
    }
}

impl fmt::Display for DeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}: {:?}", self.path, self.kind)
    }
}

impl std::error::Error for DeError {}

impl de::Error for DeError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        DeError::new(Kind::Other(msg.to_string()))
    }

    fn invalid_type(unexp: de::Unexpected<'_>, exp: &dyn de::Expected) -> Self {
        DeError::new(Kind::Type(exp.to_string(), unexp.to_string()))
    }

    fn unknown_field(field: &str, expected: &'static [&'static str]) -> Self {
        DeError::new(Kind::Value(format!("{field:?}"), format!("unknown key; the keys here are {}", expected.join(", "))))
    }
}

impl From<PyErr> for DeError {
    fn from(e: PyErr) -> Self {
        DeError::new(Kind::Python(e))
    }
}

type Res<T> = Result<T, DeError>;

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    if obj.is_none() {
        return "None".into();
    }
    obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into())
}

/// A number's text, shortened when it has hundreds of digits.
fn short(v: &Bound<'_, PyAny>) -> String {
    let text = v.to_string();
    if text.len() <= 24 {
        text
    } else {
        format!("{}… ({} digits)", &text[..12], text.trim_start_matches('-').len())
    }
}

fn wrong(want: &str, obj: &Bound<'_, PyAny>) -> DeError {
    DeError::new(Kind::Type(want.into(), type_name(obj)))
}

/// A numpy scalar (0-d, has `dtype` and `item`) as its Python value.
fn numpy_scalar<'py>(obj: &Bound<'py, PyAny>) -> Option<Bound<'py, PyAny>> {
    if obj.hasattr("dtype").ok()? && obj.getattr("ndim").ok()?.extract::<usize>().ok()? == 0 {
        obj.call_method0("item").ok()
    } else {
        None
    }
}

struct De<'a, 'py> {
    obj: Bound<'py, PyAny>,
    path: Path<'a>,
}

impl<'a, 'py> De<'a, 'py> {
    /// The object itself, or a numpy scalar's Python value.
    fn plain(&self) -> Bound<'py, PyAny> {
        if self.obj.is_instance_of::<PyFloat>() || self.obj.is_instance_of::<PyInt>() || self.obj.is_instance_of::<PyString>() {
            return self.obj.clone();
        }
        numpy_scalar(&self.obj).unwrap_or_else(|| self.obj.clone())
    }

    fn number(&self) -> Res<f64> {
        let v = self.plain();
        if v.is_instance_of::<PyBool>() || !(v.is_instance_of::<PyFloat>() || v.is_instance_of::<PyInt>()) {
            return Err(wrong("a number", &v));
        }
        v.extract::<f64>()
            .map_err(|_| DeError::new(Kind::Value(short(&v), "must be a number within the float range (|x| < 1.8e308)".into())))
    }

    fn integer(&self) -> Res<i64> {
        let v = self.plain();
        if v.is_instance_of::<PyBool>() || !v.is_instance_of::<PyInt>() {
            return Err(wrong("an integer", &v));
        }
        v.extract::<i64>().map_err(|_| DeError::new(Kind::Value(short(&v), "must be an integer in -2^63..2^63".into())))
    }

    /// The items of a list, tuple or numpy array.
    fn items(&self, want: &str) -> Res<Vec<Bound<'py, PyAny>>> {
        let obj = if self.obj.is_instance_of::<PyList>() || self.obj.is_instance_of::<PyTuple>() {
            self.obj.clone()
        } else if !self.obj.is_instance_of::<PyString>() && self.obj.hasattr("dtype")? && self.obj.hasattr("tolist")? {
            // a numpy array; a numpy scalar's tolist() is a scalar, not a sequence
            let list = self.obj.call_method0("tolist")?;
            if !list.is_instance_of::<PyList>() {
                return Err(wrong(want, &self.obj));
            }
            list
        } else {
            return Err(wrong(want, &self.obj));
        };
        Ok(obj.try_iter()?.collect::<PyResult<Vec<_>>>()?)
    }

    fn seq<'de, V: Visitor<'de>>(&self, items: Vec<Bound<'py, PyAny>>, visitor: V) -> Res<V::Value> {
        visitor.visit_seq(Seq { items: items.into_iter(), index: 0, path: &self.path })
    }
}

macro_rules! via {
    ($($method:ident),*) => {$(
        fn $method<V: Visitor<'de>>(self, visitor: V) -> Res<V::Value> {
            self.deserialize_any(visitor)
        }
    )*};
}

impl<'de> de::Deserializer<'de> for De<'_, '_> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Res<V::Value> {
        let path = self.path;
        let v = self.plain();
        let r = if v.is_none() {
            visitor.visit_unit()
        } else if v.is_instance_of::<PyBool>() {
            visitor.visit_bool(v.extract()?)
        } else if v.is_instance_of::<PyInt>() {
            self.integer().and_then(|i| visitor.visit_i64(i))
        } else if v.is_instance_of::<PyFloat>() {
            visitor.visit_f64(v.extract()?)
        } else if v.is_instance_of::<PyString>() {
            visitor.visit_str(&v.extract::<String>()?)
        } else if v.is_instance_of::<PyDict>() {
            return self.deserialize_map(visitor);
        } else {
            let items = self.items("a number, string, bool, list or dict")?;
            self.seq(items, visitor)
        };
        r.map_err(|e| e.at(&path))
    }

    fn deserialize_bool<V: Visitor<'de>>(self, visitor: V) -> Res<V::Value> {
        let v = self.plain();
        let r = if v.is_instance_of::<PyBool>() { visitor.visit_bool(v.extract()?) } else { Err(wrong("a bool", &v)) };
        r.map_err(|e| e.at(&self.path))
    }

    fn deserialize_f64<V: Visitor<'de>>(self, visitor: V) -> Res<V::Value> {
        self.number().and_then(|x| visitor.visit_f64(x)).map_err(|e| e.at(&self.path))
    }

    fn deserialize_f32<V: Visitor<'de>>(self, visitor: V) -> Res<V::Value> {
        self.deserialize_f64(visitor)
    }

    fn deserialize_i64<V: Visitor<'de>>(self, visitor: V) -> Res<V::Value> {
        self.integer().and_then(|x| visitor.visit_i64(x)).map_err(|e| e.at(&self.path))
    }

    via!(deserialize_i8, deserialize_i16, deserialize_i32, deserialize_u8, deserialize_u16, deserialize_u32, deserialize_u64);
    via!(deserialize_char, deserialize_bytes, deserialize_byte_buf, deserialize_unit, deserialize_identifier, deserialize_ignored_any);

    fn deserialize_str<V: Visitor<'de>>(self, visitor: V) -> Res<V::Value> {
        let r = match self.obj.cast::<PyString>() {
            Ok(s) => visitor.visit_str(&s.to_cow()?),
            Err(_) => Err(wrong("a string", &self.obj)),
        };
        r.map_err(|e| e.at(&self.path))
    }

    fn deserialize_string<V: Visitor<'de>>(self, visitor: V) -> Res<V::Value> {
        self.deserialize_str(visitor)
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Res<V::Value> {
        if self.obj.is_none() {
            visitor.visit_none()
        } else {
            visitor.visit_some(self)
        }
    }

    fn deserialize_unit_struct<V: Visitor<'de>>(self, _name: &'static str, visitor: V) -> Res<V::Value> {
        self.deserialize_any(visitor)
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(self, _name: &'static str, visitor: V) -> Res<V::Value> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_seq<V: Visitor<'de>>(self, visitor: V) -> Res<V::Value> {
        let path = self.path;
        self.items("a list").and_then(|items| self.seq(items, visitor)).map_err(|e| e.at(&path))
    }

    fn deserialize_tuple<V: Visitor<'de>>(self, len: usize, visitor: V) -> Res<V::Value> {
        let path = self.path;
        let r = self.items(&format!("a list of {len}")).and_then(|items| {
            if items.len() != len {
                return Err(DeError::new(Kind::Shape(items.len(), len)));
            }
            self.seq(items, visitor)
        });
        r.map_err(|e| e.at(&path))
    }

    fn deserialize_tuple_struct<V: Visitor<'de>>(self, _name: &'static str, len: usize, visitor: V) -> Res<V::Value> {
        self.deserialize_tuple(len, visitor)
    }

    fn deserialize_map<V: Visitor<'de>>(self, visitor: V) -> Res<V::Value> {
        let path = self.path;
        let r = match self.obj.cast::<PyDict>() {
            Ok(d) => {
                let entries: Vec<_> = d.iter().collect();
                visitor.visit_map(Map { entries: entries.into_iter(), value: None, key: String::new(), path: &path })
            }
            Err(_) => Err(wrong("a dict (table)", &self.obj)),
        };
        r.map_err(|e| e.at(&path))
    }

    fn deserialize_struct<V: Visitor<'de>>(self, _name: &'static str, _fields: &'static [&'static str], visitor: V) -> Res<V::Value> {
        self.deserialize_map(visitor)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Res<V::Value> {
        let s = self.obj.cast::<PyString>().map_err(|_| wrong("a string", &self.obj).at(&self.path))?.to_string_lossy().into_owned();
        visitor.visit_enum(s.into_deserializer()).map_err(|e: DeError| e.at(&self.path))
    }
}

struct Seq<'p, 'a, 'py> {
    items: std::vec::IntoIter<Bound<'py, PyAny>>,
    index: usize,
    path: &'p Path<'a>,
}

impl<'de> de::SeqAccess<'de> for Seq<'_, '_, '_> {
    type Error = DeError;

    fn next_element_seed<T: DeserializeSeed<'de>>(&mut self, seed: T) -> Res<Option<T::Value>> {
        let Some(obj) = self.items.next() else { return Ok(None) };
        let path = Path::Index(self.path, self.index);
        self.index += 1;
        seed.deserialize(De { obj, path }).map(Some).map_err(|e| e.at(&path))
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.items.len())
    }
}

struct Map<'p, 'a, 'py> {
    entries: std::vec::IntoIter<(Bound<'py, PyAny>, Bound<'py, PyAny>)>,
    value: Option<Bound<'py, PyAny>>,
    key: String,
    path: &'p Path<'a>,
}

impl<'de> de::MapAccess<'de> for Map<'_, '_, '_> {
    type Error = DeError;

    fn next_key_seed<K: DeserializeSeed<'de>>(&mut self, seed: K) -> Res<Option<K::Value>> {
        let Some((k, v)) = self.entries.next() else { return Ok(None) };
        match k.cast::<PyString>() {
            Ok(s) => {
                // reuses the buffer: no allocation per key, no round trip through str()
                self.key.clear();
                self.key.push_str(&s.to_string_lossy());
            }
            Err(_) => return Err(DeError::new(Kind::Type("string keys".into(), format!("the key {k} ({})", type_name(&k)))).at(self.path)),
        }
        self.value = Some(v);
        let key: &str = &self.key;
        seed.deserialize(key.into_deserializer()).map(Some).map_err(|e: DeError| e.at(&Path::Key(self.path, key)))
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Res<V::Value> {
        let obj = self.value.take().expect("serde asks for a value after its key");
        let path = Path::Key(self.path, &self.key);
        seed.deserialize(De { obj, path }).map_err(|e| e.at(&path))
    }
}

/// A schema struct from nested plain Python; missing keys take the core defaults.
pub(crate) fn from_py<'de, T: Deserialize<'de>>(obj: &Bound<'_, PyAny>) -> PyResult<T> {
    T::deserialize(De { obj: obj.clone(), path: Path::Root }).map_err(DeError::into_py)
}

/// An integer argument `name` by the same rules (not a bool; out of the i64 range →
/// `ParameterError`, not `OverflowError`).
pub(crate) fn int_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<i64> {
    let path = Path::Key(&Path::Root, name);
    De { obj: obj.clone(), path }.integer().map_err(|e| e.at(&path).into_py())
}
