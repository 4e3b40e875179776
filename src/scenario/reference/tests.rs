use super::*;

/// Every object schema in `schema` (the root, each type, each variant's fields), with a name.
fn objects(schema: &Value) -> Vec<(String, Value)> {
    let mut all = vec![("Scenario".to_string(), schema.clone())];
    for (name, def) in schema["$defs"].as_object().cloned().unwrap_or_default() {
        if def.get("properties").is_some() {
            all.push((name.clone(), def.clone()));
        }
        for v in def.get("oneOf").and_then(Value::as_array).cloned().unwrap_or_default() {
            for (variant, inner) in v.get("properties").and_then(Value::as_object).cloned().unwrap_or_default() {
                if inner.get("properties").is_some() {
                    all.push((format!("{name}::{variant}"), inner));
                }
            }
        }
    }
    all
}

#[test]
fn every_field_and_type_is_described() {
    every_field_is_described(&json_schema());
    every_field_is_described(&hardware_json_schema());
}

fn every_field_is_described(schema: &Value) {
    let schema = schema.clone();
    let defs = schema["$defs"].as_object().unwrap();
    for (name, def) in defs {
        assert!(description(def).is_some(), "type {name} has no doc comment");
        for v in def.get("oneOf").and_then(Value::as_array).into_iter().flatten() {
            assert!(description(v).is_some(), "a variant of {name} has no doc comment: {v}");
        }
    }
    for (name, object) in objects(&schema) {
        for (field, p) in object["properties"].as_object().unwrap() {
            let of_type = p.get("$ref").and_then(Value::as_str).and_then(|r| r.strip_prefix("#/$defs/")).and_then(|r| defs.get(r));
            assert!(description(p).or(of_type.and_then(description)).is_some(), "{name}.{field} has no doc comment");
        }
    }
}

#[test]
fn numbers_and_bounds_read_as_written() {
    assert_eq!(number(f64::from(0.1f32)), "0.1");
    assert_eq!(number(700.0), "700");
    assert_eq!(number(0.25), "0.25");
    assert_eq!(ron_value(&serde_json::json!(f64::from(0.1f32))), "0.1");
    assert_eq!(ron_value(&serde_json::json!(700.0)), "700.0");
    assert_eq!(ron_value(&serde_json::json!(10)), "10");
    assert_eq!(ron_value(&serde_json::json!({"RotateBelow": 90.0})), "RotateBelow(90.0)");
    assert_eq!(ron_value(&serde_json::json!({"width_m": 700.0, "height_m": 500.0})), "(height_m: 500.0, width_m: 700.0)");
    assert_eq!(allowed(&serde_json::json!({"type": "number", "exclusiveMinimum": 0})), "> 0");
    assert_eq!(allowed(&serde_json::json!({"type": "integer", "minimum": 1, "maximum": 1000})), "1 to 1000");
    assert_eq!(allowed(&serde_json::json!({"type": "integer", "minimum": 0})), "", "an unsigned integer's own bound");
    assert_eq!(unit("cruise_speed_m_s", None), "m/s");
    assert_eq!(unit("max_turn_rate_deg_s", None), "deg/s");
    assert_eq!(unit("x", Some("Position along x, m.")), "m");
    assert_eq!(unit("air_density_kg_m3", None), "kg/m³");
    assert_eq!(unit("capacity_mah", None), "mAh");
    assert_eq!(unit("record_every_ticks", Some("One row every this many ticks.")), "—");
}

/// Each bound the reference states is one validation enforces: the paper's static scenario with
/// one field set just outside its range is refused, naming that field. Fields are reached
/// through the scenario's own values (the variant it uses, the first element of a list), so
/// the probe walks every bound of the sections the scenario has.
#[test]
fn every_stated_bound_is_enforced_by_validation() {
    let text = crate::scenario::BUNDLED_SCENARIOS.iter().find(|(p, _)| p.ends_with("paper/dynamic_s3.ron")).unwrap().1;
    let scenario = crate::scenario::parse_scenario(std::path::Path::new("s3.ron"), text).unwrap();
    let mut value = serde_json::to_value(&scenario).unwrap();
    // Give the sections the paper's scenario leaves out a value, so their bounds are probed too.
    value["radio"]["burst"] = serde_json::json!({"good_to_bad": 0.1, "bad_to_good": 0.5, "loss_good": 0.0, "loss_bad": 1.0});
    value["radio"]["range_m"] = serde_json::json!(200.0);
    value["sensor"]["range_m"] = serde_json::json!(50.0);
    value["sensor"]["noise_sigma_m"] = serde_json::json!(0.01);
    value["swarm"]["max_speed_m_s"] = serde_json::json!(3.0);
    value["faults"] = serde_json::json!([{"RadioSilence": {"agent": 2, "from_s": 10.0, "to_s": 20.0}}]);
    value["leadership"] = serde_json::json!({"RotateBelow": 50.0});
    let checked = bounds_refused(&json_schema(), &value, crate::scenario::validate);
    assert!(checked.len() >= 40, "only {} bounds checked: {checked:?}", checked.len());
    for field in [
        "ticks_per_second",
        "swarm.formation.lateral_m",
        "radio.burst.loss_bad",
        "faults[0].to_s",
        "leadership",
        "obstacles[0].shape.radius_m",
        "swarm.agents",
    ] {
        assert!(checked.iter().any(|c| c == field), "{field} not probed: {checked:?}");
    }
}

/// The same for the hardware profile: the bundled `multirotor` (it has every section).
#[test]
fn every_stated_hardware_bound_is_enforced_by_validation() {
    let text = crate::scenario::bundled::HARDWARE.iter().find(|(name, _)| *name == "multirotor").unwrap().1;
    let profile: HardwareProfile = crate::scenario::ron_options().from_str(text).unwrap();
    let value = serde_json::to_value(&profile).unwrap();
    let checked = bounds_refused(&hardware_json_schema(), &value, crate::scenario::validate::validate_hardware);
    assert!(checked.len() >= 20, "only {} bounds checked: {checked:?}", checked.len());
    for field in ["lidar.power_w", "radio.frame_payload_bytes", "propulsion.rotor_disc_area_m2", "follower_compute.idle_w"] {
        assert!(checked.iter().any(|c| c == field), "{field} not probed: {checked:?}");
    }
}

/// Sets each bounded number under `value` just outside its bound in turn and asserts `check`
/// refuses it naming its path; returns the paths checked. A value its type cannot hold (an
/// unsigned integer below 0) is refused by the parser and not counted.
fn bounds_refused<T: serde::de::DeserializeOwned>(
    schema: &Value,
    value: &Value,
    check: impl Fn(&T) -> Result<(), crate::scenario::FieldProblem>,
) -> Vec<String> {
    let mut probes = Vec::new();
    collect_bounds(schema, schema, value, String::new(), &mut probes);
    let mut checked = Vec::new();
    for (path, pointer, outside) in probes {
        let mut bad = value.clone();
        let slot = bad.pointer_mut(&pointer).unwrap_or_else(|| panic!("{pointer}"));
        *slot = if slot.is_u64() || slot.is_i64() { serde_json::json!(outside as i64) } else { serde_json::json!(outside) };
        let Ok(parsed) = serde_json::from_value::<T>(bad) else { continue };
        let problem = check(&parsed).expect_err(&format!("{path} = {outside} passes validation"));
        assert_eq!(problem.field, path, "{path} = {outside}: {}", problem.message);
        checked.push(path);
    }
    checked
}

/// (validation's field path, JSON pointer, a value just outside the bound) for every bounded
/// number under `value`.
fn collect_bounds(root: &Value, schema: &Value, value: &Value, path: String, out: &mut Vec<(String, String, f64)>) {
    let schema = resolve(root, schema);
    let join = |path: &str, key: &str| if path.is_empty() { key.to_string() } else { format!("{path}.{key}") };
    match value {
        Value::Object(map) => {
            if let Some(props) = schema.get("properties").and_then(Value::as_object) {
                for (k, v) in map {
                    if let Some(p) = props.get(k) {
                        collect_bounds(root, p, v, join(&path, k), out);
                    }
                }
            } else if let Some(variants) = schema.get("oneOf").and_then(Value::as_array) {
                // An enum variant with data: validation names its fields without the variant.
                let Some((variant, inner)) = map.iter().next() else { return };
                let Some(branch) = variants.iter().find(|b| b.get("properties").is_some_and(|p| p.get(variant).is_some())) else { return };
                let start = out.len();
                collect_bounds(root, &branch["properties"][variant], inner, path.clone(), out);
                for probe in &mut out[start..] {
                    probe.1 = probe.1.replacen(&pointer_of(&path), &format!("{}/{variant}", pointer_of(&path)), 1);
                }
            }
        }
        Value::Array(list) => {
            if let (Some(first), Some(items)) = (list.first(), schema.get("items")) {
                collect_bounds(root, items, first, format!("{path}[0]"), out);
            }
        }
        Value::Number(_) => {
            for (key, outside) in [("exclusiveMinimum", 0.0), ("minimum", -1.0), ("maximum", 1.0), ("exclusiveMaximum", 0.0)] {
                let bound = schema.get(key).and_then(Value::as_f64).or_else(|| {
                    schema.get("anyOf").and_then(Value::as_array).and_then(|a| a.iter().find_map(|s| s.get(key).and_then(Value::as_f64)))
                });
                let integer = schema.get("type").and_then(Value::as_str) == Some("integer");
                if let Some(b) = bound {
                    if integer && key == "minimum" && b == 0.0 {
                        continue; // an unsigned integer's own bound
                    }
                    out.push((path.clone(), pointer_of(&path), b + outside));
                }
            }
        }
        _ => {}
    }
}

/// The JSON pointer of a validation path (`swarm.formation.back_m`, `obstacles[0].at.x`).
fn pointer_of(path: &str) -> String {
    path.split('.').flat_map(|part| part.split('[')).map(|p| format!("/{}", p.trim_end_matches(']'))).collect()
}

/// `schema` with a `$ref` followed (also an option's: `anyOf` a type and null).
fn resolve<'a>(root: &'a Value, schema: &'a Value) -> &'a Value {
    let schema = match schema.get("anyOf").and_then(Value::as_array).and_then(|a| a.iter().find(|s| s.get("$ref").is_some())) {
        Some(inner) => inner,
        None => schema,
    };
    match schema.get("$ref").and_then(Value::as_str).and_then(|r| r.strip_prefix("#/$defs/")) {
        Some(name) => &root["$defs"][name],
        None => schema,
    }
}
