//! The sample types, one module per subsystem.

pub mod bus;
pub mod imu;
pub mod joint;
pub mod perception;
pub mod planning;
pub mod state;
pub mod system;

pub use bus::*;
pub use imu::*;
pub use joint::*;
pub use perception::*;
pub use planning::*;
pub use state::*;
pub use system::*;
