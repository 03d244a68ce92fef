//! Small geometry toolbox for the trajectory generator: SO(3) and S² maps and second-order
//! forward-mode differentiation ([`jet`]), all on stack-allocated nalgebra types.

pub mod jet;
pub mod s2;
pub mod so3;
