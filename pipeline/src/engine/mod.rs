//! The engine: what runs any stage graph. Nothing here names a stage; the
//! stages and the commands build on it.

pub mod config;
pub mod failures;
pub mod faults;
pub mod fit;
pub mod fsutil;
pub mod graph;
pub mod hashes;
pub mod inputs;
pub mod keys;
pub mod lock;
pub mod manifest;
pub mod memory;
pub mod parquet_io;
pub mod progress;
pub mod runner;
pub mod stage;
pub mod status;
