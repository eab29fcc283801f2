//! The study's analysis as a library, above the campaign tables: the paper's figures and
//! the validation's entries, fits and report. The command line's `plot` and `validate` parse
//! their arguments and call these; a test or a script can call them alike.

pub mod figures;
pub mod paper_figures;
pub mod plot;
pub mod rise_sink;
pub mod size_ratio;
pub mod validation;
