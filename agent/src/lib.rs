//! What runs on the robot: the policy file format (the contract between trainer and robot), allocation-free policy
//! inference for the ARS fall-recovery controller, the [`robot::Robot`] hardware seam with its simulated backend,
//! and the real-time [`runtime`] (control thread, modes, safety, hot-swap, loop statistics).
//!
//! Layout: [`policy`] loads and runs networks; [`robot`] is what a backend implements (a hardware backend is one new
//! file, see its docs); [`runtime`] owns the control thread and the [`runtime::RuntimeHandle`] network tasks use.

pub mod policy;
pub mod robot;
pub mod runtime;
