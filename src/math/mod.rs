//! Small geometry toolbox for the trajectory generator: SO(3) and S² maps and second-order
//! forward-mode differentiation ([`jet`]), all on stack-allocated nalgebra types; and the
//! sample quantile ([`stats`]).

pub mod jet;
pub mod s2;
pub mod so3;
pub mod stats;
