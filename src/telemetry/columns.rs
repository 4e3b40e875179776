//! `agents.csv` rows as columns, for columnar readers (the Python bindings' NumPy arrays): the
//! same names, in the same order, as the CSV header.

use super::AgentRow;

/// One column's values.
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnValues {
    F64(Vec<f64>),
    F32(Vec<f32>),
    /// `f32` or missing (`slot_error_m` of a leader: empty in the CSV).
    OptF32(Vec<Option<f32>>),
    U32(Vec<u32>),
    Bool(Vec<bool>),
    /// Names (`mode`).
    Text(Vec<&'static str>),
}

/// A named column.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    pub name: &'static str,
    pub values: ColumnValues,
}

/// The columns of `rows`, in `agents.csv`'s order.
pub fn agent_columns(rows: &[AgentRow]) -> Vec<Column> {
    fn col(name: &'static str, values: ColumnValues) -> Column {
        Column { name, values }
    }
    let f32s = |f: fn(&AgentRow) -> f32| ColumnValues::F32(rows.iter().map(f).collect());
    vec![
        col("t_s", ColumnValues::F64(rows.iter().map(|r| r.t_s).collect())),
        col("agent", ColumnValues::U32(rows.iter().map(|r| r.agent).collect())),
        col("x_m", f32s(|r| r.x_m)),
        col("y_m", f32s(|r| r.y_m)),
        col("heading_rad", f32s(|r| r.heading_rad)),
        col("mode", ColumnValues::Text(rows.iter().map(|r| r.mode.name()).collect())),
        col("sensor_on", ColumnValues::Bool(rows.iter().map(|r| r.sensor_on).collect())),
        col("energy_mwh", ColumnValues::F64(rows.iter().map(|r| r.energy_mwh).collect())),
        col("battery_pct", f32s(|r| r.battery_pct)),
        col("slot_error_m", ColumnValues::OptF32(rows.iter().map(|r| r.slot_error_m).collect())),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mode::Mode;

    fn row(agent: u32, slot: Option<f32>) -> AgentRow {
        AgentRow {
            t_s: 0.1 * f64::from(agent),
            agent,
            x_m: 1.5,
            y_m: -2.0,
            heading_rad: 0.25,
            mode: Mode::LowConscious,
            sensor_on: agent == 1,
            energy_mwh: 3.0,
            battery_pct: 99.0,
            slot_error_m: slot,
        }
    }

    #[test]
    fn the_columns_are_the_csv_header_in_its_order_with_every_rows_values() {
        let rows = [row(1, None), row(2, Some(0.5))];
        let csv = String::from_utf8(crate::telemetry::csv_bytes(&rows).unwrap()).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let columns = agent_columns(&rows);
        assert_eq!(columns.iter().map(|c| c.name).collect::<Vec<_>>(), header);
        assert_eq!(columns[1].values, ColumnValues::U32(vec![1, 2]));
        assert_eq!(columns[5].values, ColumnValues::Text(vec!["low"; 2]));
        assert_eq!(columns[6].values, ColumnValues::Bool(vec![true, false]));
        assert_eq!(columns[9].values, ColumnValues::OptF32(vec![None, Some(0.5)]));
    }
}
