//! Controller design: the LQ regulator that supervises the cart-pole and competes with it.

pub mod battery;
pub mod lq;
pub mod recovery;

pub use battery::{Battery, battery};
pub use lq::{LqController, LqDesign, LqError, LqVariant, LqWeights, design};
pub use recovery::{Recovery, RecoveryTracker, run_recovery, simulate};
