//! What goes to and from files: result tables as Parquet or CSV written atomically
//! ([`trace`]), plots ([`plot`]) and the provenance written into results ([`provenance`]).

pub mod plot;
pub mod provenance;
pub mod trace;
