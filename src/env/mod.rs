//! Environments: the grid world, the cart-pole and its box discretisation. No I/O here.

pub mod boxes;
pub mod cartpole;
pub mod gridworld;
pub mod trig;
