//! Sylvac digital indicators on serial lines (or V-MUX / Bluetooth virtual ports).

pub mod client;
pub mod probe;
pub mod protocol;
pub mod virtual_indicator;
