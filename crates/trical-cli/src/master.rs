//! `trical master`: the mastering step (thesis §2.5). With the 1.5-in master ball seated in
//! the probe, preset all three indicators to +6.350 mm (= (38.1 − 25.4)/2) so that each
//! reading becomes one coordinate of a 1-in ball's centre in the TCP frame, read back, and
//! refuse to continue if a read-back disagrees.

use std::path::PathBuf;

use trical_io::cell::{Cell, CellError};
use trical_io::sylvac::probe::TRICAL_PRESET_MM;

/// Arguments of `trical master`.
#[derive(Debug, clap::Args)]
pub struct MasterArgs {
    /// Cell TOML (its `[probe]` ports).
    #[arg(long, value_name = "FILE")]
    cell: PathBuf,
    /// Preset, mm (TriCal with a 1.5-in master ball and 1-in datum balls: 6.350).
    #[arg(long, default_value_t = TRICAL_PRESET_MM)]
    preset_mm: f64,
}

/// Run `trical master`.
pub fn run(a: &MasterArgs, json: bool) -> anyhow::Result<()> {
    let cell = Cell::read(&a.cell)?;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let back = rt.block_on(async {
        let mut probe = cell.open_probe()?;
        probe
            .master(a.preset_mm)
            .await
            .map_err(|source| CellError::Device {
                device: "mastering".into(),
                source,
            })
    })?;
    if json {
        crate::output::json_line(&serde_json::json!({
            "mastered": true,
            "preset_mm": a.preset_mm,
            "read_back_mm": back,
        }))
    } else {
        crate::output::text(&format!(
            "mastered: indicators read back {:+.4} {:+.4} {:+.4} mm (preset {:+.3} mm); readings are now the ball centre in the TCP frame",
            back[0], back[1], back[2], a.preset_mm
        ))
    }
}
