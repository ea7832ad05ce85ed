//! What runs on the robot: the policy file format (the contract between trainer and robot) and allocation-free
//! policy inference for the ARS fall-recovery controller.

pub mod policy;
