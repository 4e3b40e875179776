//! What the spawned entities take in the world's tables: per table, its components, rows,
//! reserved capacity and bytes per row. Read by `ecoswarm bench` (its `tables`); nothing in a
//! tick reads it.

use bevy_ecs::prelude::*;
use bevy_ecs::resource::IsResource;
use serde::Serialize;

/// Change-detection ticks bevy keeps per component per row (added and changed, 4 B each), B.
pub const TICK_BYTES_PER_COMPONENT: usize = 8;

/// One table of entities (resources left out).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TableFootprint {
    /// Its components' type names without their paths, in the table's order.
    pub components: Vec<String>,
    /// Entities in it.
    pub rows: u32,
    /// Rows it has room for.
    pub capacity: usize,
    /// Component data per row, B.
    pub data_bytes_per_row: usize,
    /// Change ticks per row (`TICK_BYTES_PER_COMPONENT` per component), B.
    pub tick_bytes_per_row: usize,
}

impl TableFootprint {
    /// What the table holds in all, data and ticks over its capacity, B.
    pub fn bytes(&self) -> usize {
        self.capacity * (self.data_bytes_per_row + self.tick_bytes_per_row)
    }
}

/// Every table that holds an entity, in table order. Components stored in sparse sets are not in
/// a table and are not counted; neither is bevy's bookkeeping per entity.
pub fn table_footprints(world: &World) -> Vec<TableFootprint> {
    let resource = world.components().component_id::<IsResource>();
    let mut seen = std::collections::BTreeSet::new();
    let mut out = Vec::new();
    for archetype in world.archetypes().iter() {
        if archetype.is_empty() || resource.is_some_and(|r| archetype.contains(r)) || !seen.insert(archetype.table_id().as_usize()) {
            continue;
        }
        let Some(table) = world.storages().tables.get(archetype.table_id()) else { continue };
        let infos: Vec<_> = archetype.table_components().filter_map(|c| world.components().get_info(c)).collect();
        out.push(TableFootprint {
            components: infos.iter().map(|i| short_name(&i.name().to_string())).collect(),
            rows: table.entity_count(),
            capacity: table.capacity(),
            data_bytes_per_row: infos.iter().map(|i| i.layout().size()).sum(),
            tick_bytes_per_row: TICK_BYTES_PER_COMPONENT * infos.len(),
        });
    }
    out
}

/// `a::b::C<d::E>` → `C<E>`.
fn short_name(full: &str) -> String {
    let mut out = String::new();
    let mut word = String::new();
    for ch in full.chars() {
        if ch.is_alphanumeric() || ch == '_' || ch == ':' {
            word.push(ch);
        } else {
            out.push_str(word.rsplit("::").next().unwrap_or(""));
            word.clear();
            out.push(ch);
        }
    }
    out.push_str(word.rsplit("::").next().unwrap_or(""));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_lose_their_paths_inside_generics_too() {
        assert_eq!(short_name("ecoswarm::agent::Pose"), "Pose");
        assert_eq!(short_name("ecoswarm::frames::Shared<ecoswarm::frames::map::MapState>"), "Shared<MapState>");
        assert_eq!(short_name("Plain"), "Plain");
    }
}
