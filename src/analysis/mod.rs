//! What is made of results: Pareto ranking, filters and plots ([`pareto`]), and the
//! comparisons that hold one backend or controller to another ([`validate`]).

pub mod pareto;
pub mod validate;
