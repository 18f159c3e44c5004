//! One module per subcommand.

pub mod common;
pub mod compare;
pub mod docs;
pub mod drive;
pub mod envelope;
pub mod inspect;
pub mod modes;
pub mod preset;
pub mod road;
