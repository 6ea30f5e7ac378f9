//! Running plants in time: the open loop ([`open_loop`], with its inputs [`input`]), the
//! recorder and the validity monitor ([`record`]), the stiffness guard ([`stiffness`]), the
//! closed loop ([`closed_loop`]), the outputs derived from a run's record ([`derived`]) and
//! batches on the rayon pool ([`batch`]).

pub mod batch;
pub mod input;
pub mod record;
pub mod stiffness;
pub mod open_loop;
pub mod closed_loop;
pub mod derived;
