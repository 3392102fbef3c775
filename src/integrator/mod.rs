//! Numerical integration: an explicit embedded Runge–Kutta pair with dense
//! output, and bracketed root finding for events on that dense output.

pub mod dopri5;
pub mod roots;
