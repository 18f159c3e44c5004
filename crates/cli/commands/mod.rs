//! One module per subcommand.

pub mod compare;
pub mod drive;
pub mod inspect;
pub mod mcap_glue;
pub mod modes;
pub mod preset;
pub mod road;
