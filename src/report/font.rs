//! The report's font: Liberation Sans (SIL Open Font License 1.1, text in
//! `assets/fonts/OFL.txt`), embedded in the binary and registered with plotters' `ab_glyph`
//! text renderer, so figures need no system fonts.

use std::sync::OnceLock;

/// The family name the figures ask plotters for.
pub(crate) const FAMILY: &str = "sans-serif";

static REGULAR: &[u8] = include_bytes!("../../assets/fonts/LiberationSans-Regular.ttf");
static BOLD: &[u8] = include_bytes!("../../assets/fonts/LiberationSans-Bold.ttf");

/// Register the embedded font once per process; later calls return the first result.
pub(crate) fn ensure_registered() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        use plotters::style::{register_font, FontStyle};
        register_font(FAMILY, FontStyle::Normal, REGULAR)
            .map_err(|_| "embedded Liberation Sans Regular is not a valid font".to_string())?;
        register_font(FAMILY, FontStyle::Bold, BOLD)
            .map_err(|_| "embedded Liberation Sans Bold is not a valid font".to_string())?;
        Ok(())
    })
    .clone()
}
