//! The bottom of the binding: conversions between Python objects and the core's values,
//! shared by every binding file above. Imports nothing of the binding but
//! [`crate::errors`] (the exception a conversion raises). Bottom to top:
//!
//! * [`arrays`]: array-likes ↔ slices and nalgebra matrices (`as_array`, `table_arg`,
//!   `vector_arg`, `matrix_to_py`, …);
//! * [`de`]: a serde `Deserializer` over plain Python (dicts, lists, numbers), strict
//!   about types, whose errors name the dotted field;
//! * [`args`]: scalar arguments read strictly (`float_arg`, `usize_arg`, …) and the
//!   `TypeError` naming an argument;
//! * [`scenario`]: a scenario dict as the core's `Scenario` and as the loop it builds,
//!   the argument of every entry point that takes a scenario.

pub(crate) mod arrays;
pub(crate) mod de;
pub(crate) mod args;
pub(crate) mod scenario;

pub(crate) use args::{bool_arg, count_arg, float_arg, pair_arg, str_arg, type_error, usize_arg};
pub(crate) use arrays::{array_py, as_array, matrix_to_py, rows_arg, rows_to_py, shape_str, table_arg, vec_to_py, vector_arg};
pub(crate) use de::{from_py, int_arg};
pub(crate) use scenario::{config_arg, scenario_arg};
