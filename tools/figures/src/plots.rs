//! One file per figure: its data struct (plain, public fields) and its drawing code.

pub mod catch_times;
pub mod latency;
pub mod learning_curve;
pub mod population;
pub mod raster;
pub mod rates;
pub mod sensors;
pub mod stdp;
pub mod summary;
pub mod weight_distribution;
pub mod weights;
