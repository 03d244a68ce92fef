//! refspread — a test bench for impact-aware dual-arm robot control with task-based
//! reference spreading (Beumer, TU/e 2019).
//!
//! Module map:
//! - [`model`]: the controller's own robot model (URDF, kinematics, dynamics, the box body);
//! - [`scene`]: the physical setup both sides are built from;
//! - [`interface`]: the sensor-reading and torque-command types, the only plant/controller link;
//! - [`plant`]: the rapier simulation (the only module that imports rapier).

pub mod cli;
pub mod control;
pub mod fields;
pub mod host;
pub mod interface;
pub mod math;
pub mod model;
pub mod outcome;
pub mod output;
pub mod plant;
pub mod plot;
pub mod replay;
pub mod report;
pub mod rng;
pub mod scenario;
pub mod scene;
pub mod sim;
pub mod sweep;
pub mod trace;
pub mod trajectory;

/// The polars API of the crate: polars-core's data frames and polars-io's Parquet reader and
/// writer, under the paths of the `polars` umbrella crate (`polars::prelude`, `polars::io`).
pub mod polars {
    // both preludes export a `slice` module (unused here)
    #[allow(ambiguous_glob_reexports)]
    pub mod prelude {
        pub use polars_core::prelude::*;
        pub use polars_io::prelude::*;
    }
    pub use polars_io as io;
}
