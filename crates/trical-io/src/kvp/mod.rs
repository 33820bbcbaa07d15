//! KUKAVARPROXY: reading and writing KRL global variables of a KUKA controller over TCP.

pub mod codec;
pub mod krl;
