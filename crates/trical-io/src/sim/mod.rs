//! The simulated cell, one physics ([`trical_core::sim::physics::CellPhysics`]) wrapped
//! twice: [`in_process`] behind the campaign's device traits (no sockets, no timing) and
//! [`loopback`] behind the real protocols (KUKAVARPROXY on 127.0.0.1, Sylvac on
//! pseudo-terminals or in-memory streams), so the same seed and commands give the same
//! joints and readings through either.

pub mod in_process;
pub mod loopback;
