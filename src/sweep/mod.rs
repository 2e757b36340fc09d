//! Design-space sweeps: sweep files and design enumeration ([`file`]), shards ([`shard`]), the
//! input fingerprint ([`fingerprint`]), resumable runs writing one Parquet part per chunk
//! ([`run`]), the results table ([`table`]) and merging the parts ([`merge`]).

pub mod driveability;
pub mod file;
pub mod fingerprint;
pub mod merge;
pub mod run;
pub mod shard;
pub mod table;

pub use file::{
    apply, axis_column, axis_spec, axis_values, base_value, AxisSpec, RangeSpec, Sampling, Sweep,
    SweepFile, MAX_AXIS_VALUES, MAX_DESIGNS,
};
pub use fingerprint::Fingerprint;
pub use merge::{merge, read_part, MergeReport};
pub use run::{parts, run_sweep, Manifest, RunOptions, RunSummary};
pub use shard::Shard;
pub use table::{chunk_table, epa_combined_mpg};
