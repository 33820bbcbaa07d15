//! KUKAVARPROXY: reading and writing KRL global variables of a KUKA controller over TCP.

pub mod client;
pub mod codec;
pub mod krl;
pub mod link;
pub mod virtual_controller;
