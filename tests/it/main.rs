//! The integration tests, in one binary (nalgebra's layout): one link instead of twenty, which
//! was most of a clean CI run. Each file is a module; `common` holds the shared helpers (the
//! flight generator, the ULog writer, the double-double evaluator).

mod common;

mod autopilot_profiles;
mod cli_frd;
mod cli_norm;
mod cli_plots_export;
mod cli_robust;
mod cli_simulate;
mod cli_sweep;
mod cli_trust;
mod cli_tune;
mod cli_up_front;
mod dataflash;
mod hinf_hard;
mod hinf_props;
mod hinf_reference;
mod identify;
mod layering;
mod paper_regression;
mod readme;
mod review;
mod sampled_loop;
mod sim;
mod ss_plants;
mod tuning_props;
