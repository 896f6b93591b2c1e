//! The subcommands' `run`: each takes the validated configuration of `crate::cli` and does the
//! work through the library, then prints and writes what the configuration planned.

pub mod analyze;
pub mod identify;
pub mod norm;
pub mod review;
pub mod robust;
pub mod simulate;
pub mod sweep;
pub mod tune;
