//! Sylvac digital indicators on serial lines (or V-MUX / Bluetooth virtual ports).

pub mod protocol;
