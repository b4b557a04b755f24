//! kedopt: kineto-elasto-dynamic (KED) modelling and gradient-free design optimisation of the
//! 2-DoF rotational parallel mechanism with an articulated travelling platform.

pub mod analysis;
pub mod bits;
pub mod cli;
pub mod exec;
pub mod fe;
pub mod geometry;
pub mod ked;
pub mod kinematics;
pub mod linalg;
pub mod mechanism;
pub mod modal;
pub mod optim;
pub mod report;
pub mod results;
pub mod run;
pub mod study;
