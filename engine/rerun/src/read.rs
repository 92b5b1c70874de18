//! Reading a recording back: which entities it holds, how many rows each has on the simulated-time
//! timeline, and the values of the scalars and transforms (for tests and for `sim` to report).

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use rerun::components::{LineStrip3D, Scalar, Translation3D};
use rerun::log::Chunk;
use rerun::{ChunkStore, ChunkStoreConfig, Component, ComponentIdentifier, Scalars, StoreKind};
use rerun::{LineStrips3D, TimelineName, Transform3D};

use crate::SIM_TIME;
use crate::error::RerunError;

/// What one entity holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EntityRows {
    /// Rows on the [`SIM_TIME`] timeline (one per logged tick or event).
    pub time_rows: usize,
    /// Whether it has static data (geometry, looks, line names, the summary).
    pub has_static: bool,
}

/// The contents of a recording file: its entities and their data.
pub struct Contents {
    /// Every entity of the recording(s) in the file, by path without the leading `/`
    /// (`run/world/base/platform`). Includes the SDK's own `__properties`.
    pub entities: BTreeMap<String, EntityRows>,
    chunks: Vec<Arc<Chunk>>,
}

impl std::fmt::Debug for Contents {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Contents")
            .field("entities", &self.entities)
            .field("chunks", &self.chunks.len())
            .finish()
    }
}

/// An entity path as [`Contents`] keys it: no leading `/`.
fn entity_key(chunk: &Chunk) -> String {
    chunk
        .entity_path()
        .to_string()
        .trim_start_matches('/')
        .to_string()
}

/// Loads the `.rrd` file at `path` with rerun's own decoder and lists its entities; every
/// recording in the file is included (blueprints are not).
pub fn read_back(path: &Path) -> Result<Contents, RerunError> {
    let mut file = std::fs::File::open(path).map_err(|source| RerunError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    // No compaction: the chunks stay as they were written (the row counts are the same either way).
    let stores = ChunkStore::from_rrd_reader(&ChunkStoreConfig::COMPACTION_DISABLED, &mut file)
        .map_err(|e| RerunError::Decode {
            path: path.to_path_buf(),
            reason: format!("{e:#}"),
        })?;
    let sim_time = TimelineName::from(SIM_TIME);
    let mut entities: BTreeMap<String, EntityRows> = BTreeMap::new();
    let mut chunks = Vec::new();
    for (id, store) in &stores {
        if id.kind() != StoreKind::Recording {
            continue;
        }
        for chunk in store.iter_physical_chunks() {
            let rows = entities.entry(entity_key(chunk)).or_default();
            if chunk.is_static() {
                rows.has_static = true;
            } else if chunk.timelines().contains_key(&sim_time) {
                rows.time_rows += chunk.num_rows();
            }
            chunks.push(chunk.clone());
        }
    }
    Ok(Contents { entities, chunks })
}

impl Contents {
    /// Rows of `entity` on the [`SIM_TIME`] timeline; 0 for an entity the file does not have.
    pub fn time_rows(&self, entity: &str) -> usize {
        self.entities.get(entity).map_or(0, |e| e.time_rows)
    }

    /// The values of one component of `entity` on [`SIM_TIME`], as (time in s, the row's values
    /// turned by `f`), sorted by time.
    fn rows<C: Component, T>(
        &self,
        entity: &str,
        component: ComponentIdentifier,
        f: impl Fn(&[C]) -> T,
    ) -> Vec<(f64, T)> {
        let sim_time = TimelineName::from(SIM_TIME);
        let mut rows: Vec<(f64, T)> = Vec::new();
        for chunk in self.chunks.iter().filter(|c| entity_key(c) == entity) {
            if !chunk.timelines().contains_key(&sim_time) {
                continue;
            }
            let times = chunk.iter_component_indices(sim_time, component);
            let values = chunk.iter_component::<C>(component);
            rows.extend(
                times
                    .zip(values)
                    .map(|((t, _), v)| (t.as_i64() as f64 * 1e-9, f(v.as_slice()))),
            );
        }
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        rows
    }

    /// The scalars of a series entity per row (time in s, one value per line), sorted by time.
    pub fn scalars(&self, entity: &str) -> Vec<(f64, Vec<f64>)> {
        self.rows::<Scalar, _>(entity, Scalars::descriptor_scalars().component, |v| {
            v.iter().map(|s| s.0.0).collect()
        })
    }

    /// The translations of a `Transform3D` entity per row (time in s, x, y, z as stored: f32 m),
    /// sorted by time.
    pub fn translations(&self, entity: &str) -> Vec<(f64, [f32; 3])> {
        self.rows::<Translation3D, _>(
            entity,
            Transform3D::descriptor_translation().component,
            |v| v.first().map_or([f32::NAN; 3], |t| t.0.0),
        )
    }

    /// The strips of a `LineStrips3D` entity per row (time in s, each strip's points as stored: f32
    /// m), sorted by time.
    pub fn line_strips(&self, entity: &str) -> Vec<(f64, Vec<Vec<[f32; 3]>>)> {
        self.rows::<LineStrip3D, _>(entity, LineStrips3D::descriptor_strips().component, |v| {
            v.iter()
                .map(|strip| strip.0.iter().map(|p| p.0).collect())
                .collect()
        })
    }
}
