//! Table and column definitions, and their conversion to Arrow schemas.

use std::collections::HashMap;
use std::sync::Arc;

use arrow_schema::{DataType, Field, Schema, SchemaRef};

use crate::metadata::{FIELD_DOC_KEY, FIELD_UNIT_KEY, META_SCHEMA_VERSION, META_TABLE};

/// One column of a table.
#[derive(Debug, Clone, Copy)]
pub struct ColumnDef {
    pub name: &'static str,
    /// Builds the Arrow type (a function because nested types are not `const`).
    pub data_type: fn() -> DataType,
    pub nullable: bool,
    /// Unit of the values: "s", "Hz", "frames @ fps", "rad", "" when unitless.
    pub unit: &'static str,
    /// One-line description.
    pub doc: &'static str,
}

/// Whether a table is produced by the pipeline today or only declared, so the
/// format is visible as a whole before the stage that writes it exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableStatus {
    /// Produced by a stage; the schema is binding for its version.
    Stable,
    /// Declared ahead of its stage; the issue that implements it may refine
    /// it, with a version bump.
    Draft,
}

/// A table of the dataset.
#[derive(Debug, Clone, Copy)]
pub struct TableDef {
    pub name: &'static str,
    /// Schema version; bumped on any change of columns or their meaning.
    pub version: u32,
    pub status: TableStatus,
    /// The stage that writes it.
    pub stage: &'static str,
    /// What one row is.
    pub grain: &'static str,
    /// How the table is split into files.
    pub sharding: &'static str,
    pub doc: &'static str,
    pub columns: &'static [ColumnDef],
}

impl ColumnDef {
    /// The Arrow field, with doc and unit attached as field metadata.
    pub fn field(&self) -> Field {
        let mut meta = HashMap::new();
        meta.insert(FIELD_DOC_KEY.to_string(), self.doc.to_string());
        if !self.unit.is_empty() {
            meta.insert(FIELD_UNIT_KEY.to_string(), self.unit.to_string());
        }
        Field::new(self.name, (self.data_type)(), self.nullable).with_metadata(meta)
    }
}

impl TableDef {
    /// The table's Arrow schema, with table name and version as schema metadata.
    pub fn schema(&self) -> SchemaRef {
        let fields: Vec<Field> = self.columns.iter().map(ColumnDef::field).collect();
        let mut meta = HashMap::new();
        meta.insert(META_TABLE.to_string(), self.name.to_string());
        meta.insert(META_SCHEMA_VERSION.to_string(), self.version.to_string());
        Arc::new(Schema::new_with_metadata(fields, meta))
    }

    /// Position of a column by name.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c.name == name)
    }
}
