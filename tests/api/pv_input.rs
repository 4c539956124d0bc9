//! Bad PV input (formats/pv.md): every malformed array file and series line gives one
//! located error, and `penumbra pv` then writes nothing.

use penumbra::pv::{self, Mounting, PvArray, Series, Sky};

const GOOD: &str = r#"{
  "penumbra_pv": 1,
  "rows": {"count": 3, "width": 2.0, "height": 1.5, "gcr": 0.3},
  "mounting": {"type": "tracker"}
}"#;

fn array_err(text: &str) -> String {
    PvArray::parse(text.as_bytes(), "a.json")
        .expect_err("refused")
        .to_string()
}

/// Replace `from` by `to` in the good file and read it: the error's text.
fn with(from: &str, to: &str) -> String {
    assert!(GOOD.contains(from), "{from}");
    array_err(&GOOD.replace(from, to))
}

#[test]
fn the_good_file_reads() {
    let a = PvArray::parse(GOOD.as_bytes(), "a.json").unwrap();
    assert_eq!(a.rows.len(), 3);
    assert!((a.rows[1].x - 2.0 / 0.3).abs() < 1e-12);
}

#[test]
fn p_size_p_utf8_p_json() {
    let big = format!("{}{}", GOOD, " ".repeat(1 << 20));
    assert!(array_err(&big).starts_with("a.json:1:1: file is"));
    let e = PvArray::parse(b"{\n  \"penumbra_pv\": \xff}", "a.json").unwrap_err();
    assert_eq!(e.at.line, 2);
    assert!(
        e.to_string().contains("invalid UTF-8 at byte offset 19"),
        "{e}"
    );
    assert!(array_err("{\n  \"penumbra_pv\": 1,,\n}").starts_with("a.json:2:"));
}

#[test]
fn p_fields_and_p_version() {
    let e = with("\"gcr\": 0.3", "\"gcr\": 0.3, \"pich\": 3");
    assert!(
        e.starts_with("a.json:3:") && e.contains("unknown field `pich`"),
        "{e}"
    );
    let e = with("\"count\": 3", "\"count\": \"3\"");
    assert!(
        e.starts_with("a.json:3:") && e.contains("invalid type"),
        "{e}"
    );
    let e = array_err("{\"penumbra_pv\": 1, \"mounting\": {\"type\": \"tracker\"}}");
    assert!(e.contains("missing field `rows`"), "{e}");
    let e = with("\"penumbra_pv\": 1", "\"penumbra_pv\": 2");
    assert!(
        e.starts_with("a.json:2:18: penumbra_pv: format version 2"),
        "{e}"
    );
}

#[test]
fn p_rows_and_p_spacing() {
    assert!(with("\"count\": 3", "\"count\": 0").starts_with("a.json:3:21: rows.count: 0 is not"));
    assert!(with("\"width\": 2.0", "\"width\": -2").starts_with("a.json:3:33: rows.width:"));
    assert!(with("\"height\": 1.5", "\"height\": 0").contains("rows.height: 0 is not a length"));
    let e = with("\"gcr\": 0.3", "\"gcr\": 1.5");
    assert!(
        e.starts_with("a.json:3:60: rows.gcr: 1.5 is not a ground coverage ratio"),
        "{e}"
    );
    let e = with("\"gcr\": 0.3", "\"gcr\": 0.3, \"pitch\": 5");
    assert!(e.contains("either pitch or gcr, not both"), "{e}");
    let e = with(", \"gcr\": 0.3", "");
    assert!(
        e.starts_with("a.json:3:11: rows: the spacing is missing"),
        "{e}"
    );
    let e = with("\"gcr\": 0.3", "\"gcr\": 0.3, \"cells_back\": 0");
    assert!(
        e.contains("rows.cells_back: 0 is not a whole number in [1, 1000]"),
        "{e}"
    );
}

#[test]
fn p_override_and_p_order() {
    let e = with(
        "\"gcr\": 0.3",
        "\"gcr\": 0.3, \"overrides\": [{\"row\": 3}]",
    );
    assert!(
        e.contains("rows.overrides[0].row: row 3 does not exist"),
        "{e}"
    );
    let e = with(
        "\"gcr\": 0.3",
        "\"gcr\": 0.3, \"overrides\": [{\"row\": 1}, {\"row\": 1}]",
    );
    assert!(
        e.contains("rows.overrides[1].row: row 1 is already overridden"),
        "{e}"
    );
    let e = with(
        "\"gcr\": 0.3",
        "\"gcr\": 0.3, \"overrides\": [{\"row\": 1, \"x\": -1}]",
    );
    assert!(e.contains("rows must stand in order of x"), "{e}");
}

#[test]
fn p_mounting_and_p_geometry() {
    let e = with(
        "{\"type\": \"tracker\"}",
        "{\"type\": \"fixed\", \"tilt\": 30, \"surface_azimuth\": 45}",
    );
    assert!(
        e.contains("mounting.surface_azimuth: 45 does not face across the rows"),
        "{e}"
    );
    let e = with(
        "{\"type\": \"tracker\"}",
        "{\"type\": \"fixed\", \"tilt\": 95, \"surface_azimuth\": 90}",
    );
    assert!(e.contains("mounting.tilt: 95 is not an angle"), "{e}");
    // Rows 1 m apart, 2 m wide, flat: they lie on one another.
    let e = array_err(&GOOD.replace("\"gcr\": 0.3", "\"pitch\": 1").replace(
        "{\"type\": \"tracker\"}",
        "{\"type\": \"fixed\", \"tilt\": 0, \"surface_azimuth\": 90}",
    ));
    assert!(
        e.starts_with("a.json:4:") && e.contains("rows 0 and 1 overlap"),
        "{e}"
    );
    // A row whose low edge reaches the ground.
    let e = array_err(&GOOD.replace("\"height\": 1.5", "\"height\": 0.5").replace(
        "{\"type\": \"tracker\"}",
        "{\"type\": \"fixed\", \"tilt\": 60, \"surface_azimuth\": 90}",
    ));
    assert!(e.contains("row 0 reaches the ground"), "{e}");
}

#[test]
fn p_ground_p_modules_p_tube_p_sky() {
    let g = |ground: &str| {
        array_err(&GOOD.replace(
            "\"mounting\": {\"type\": \"tracker\"}",
            &format!("\"mounting\": {{\"type\": \"tracker\"}},\n  {ground}"),
        ))
    };
    let e = g("\"ground\": {\"profile\": {\"type\": \"polyline\", \"points\": [[0, 0]]}}");
    assert!(e.contains("a polyline needs at least 2 points"), "{e}");
    let e = g("\"ground\": {\"profile\": {\"type\": \"polyline\", \"points\": [[0, 0], [0, 1]]}}");
    assert!(
        e.contains("ground.profile.points[1][0]: x must increase"),
        "{e}"
    );
    let e = g("\"ground\": {\"extent\": {\"type\": \"truncated\", \"from\": 5, \"to\": 1}}");
    assert!(
        e.contains("ground.extent.to: the ground must end after it starts"),
        "{e}"
    );
    let e = g("\"ground\": {\"albedo\": 1.0}");
    assert!(
        e.starts_with("a.json:5:24: ground.albedo: 1 is not an albedo in [0, 1)"),
        "{e}"
    );
    let e = g(
        "\"ground\": {\"albedo\": [{\"to\": 3, \"albedo\": 0.1}, {\"to\": 5, \"albedo\": 0.2}]}",
    );
    assert!(
        e.contains("ground.albedo[1].to: the last piece goes on without end"),
        "{e}"
    );
    let e = g("\"ground\": {\"albedo\": [{\"albedo\": 0.1}, {\"albedo\": 0.2}]}");
    assert!(
        e.contains("ground.albedo[0]: every piece but the last needs its end"),
        "{e}"
    );
    let e = g("\"modules\": {\"transmittance\": 0.98}");
    assert!(
        e.contains("modules.transmittance: reflectance and transmittance"),
        "{e}"
    );
    let e = g("\"torque_tube\": {\"radius\": 0.1, \"offset\": 0.1}");
    assert!(
        e.contains("torque_tube.offset: the tube's centre must be more than its radius"),
        "{e}"
    );
    let e = g("\"torque_tube\": {\"radius\": 0.1, \"offset\": 0.2, \"sides\": 2}");
    assert!(
        e.contains("torque_tube.sides: 2 is not a whole number in [3, 64]"),
        "{e}"
    );
    let e = g("\"sky\": {\"model\": \"perez\", \"horizon_band\": 100}");
    assert!(e.contains("sky.horizon_band: 100 is not an angle"), "{e}");
    let e = g("\"sky\": {\"model\": \"hay\"}");
    assert!(e.contains("unknown variant `hay`"), "{e}");
}

/// Trackers along the y axis under an isotropic sky: the series needs a rotation per
/// daylight step and no extraterrestrial irradiance.
fn trackers() -> PvArray {
    PvArray::uniform(3, 5.0, 1.5, 2.0, Mounting::Tracker)
}

fn series_err(text: &str, array: &PvArray) -> String {
    Series::parse(text.as_bytes(), "s.csv", array)
        .expect_err("refused")
        .to_string()
}

const HEADER: &str = ",dni,dhi,solar_zenith,solar_azimuth,surface_tilt,surface_azimuth\n";

#[test]
fn a_good_series_with_nights() {
    let text = format!(
        "{HEADER}2019-01-01 07:00:00-07:00,0.0,0.0,95.6,113.7,,\n2019-01-01 08:00:00-07:00,422.4,7.4,84.2,121.7,16.3,90.0\n2019-01-01 13:00:00-07:00,974.3,50.7,55.7,189.0,12.9,270.0\n"
    );
    let s = Series::parse(text.as_bytes(), "s.csv", &trackers()).unwrap();
    assert_eq!(s.lines, vec![2, 3, 4]);
    let th = s.tracker_theta.unwrap();
    assert!(th[0].is_nan() && th[1] == 16.3 && th[2] == -12.9, "{th:?}");
    assert_eq!(pv::day_of_year("2019-12-31").unwrap(), 365);
    assert_eq!(pv::day_of_year("2020-12-31T00:00").unwrap(), 366);
}

#[test]
fn t_header_t_fields_t_num() {
    let e = series_err("dni,dhi,solar_zenith\n1,2,3\n", &trackers());
    assert_eq!(e, "s.csv:1:1: the header has no column solar_azimuth (it needs solar_zenith, solar_azimuth, dni and dhi)");
    let e = series_err(
        "dni,dni,dhi,solar_zenith,solar_azimuth,tracker_theta\n",
        &trackers(),
    );
    assert!(
        e.starts_with("s.csv:1:5: column 2 (dni) appears twice"),
        "{e}"
    );
    let e = series_err("dni,dhi,solar_zenith,solar_azimuth\n", &trackers());
    assert!(e.contains("the rows are trackers"), "{e}");
    let e = series_err(&format!("{HEADER}2019-01-01 08:00,1,2,3\n"), &trackers());
    assert_eq!(e, "s.csv:2:23: expected 7 fields as in the header, found 4");
    let e = series_err(
        &format!("{HEADER}2019-01-01 08:00,1x,2,30,100,10,90\n"),
        &trackers(),
    );
    assert!(
        e.starts_with("s.csv:2:18: column 2 (dni): '1x' is not a number"),
        "{e}"
    );
    let e = series_err(
        &format!("{HEADER}2019-01-01 08:00,1e999,2,30,100,10,90\n"),
        &trackers(),
    );
    assert!(e.contains("overflows a 64-bit float"), "{e}");
    let e = series_err(HEADER, &trackers());
    assert_eq!(
        e,
        "s.csv:1:1: no step: the header is not followed by any line of values"
    );
    let e = series_err(
        &format!("{HEADER}2019-01-01 08:00,1,2,30,100,10,90\r\r\n"),
        &trackers(),
    );
    assert!(
        e.contains("carriage return not followed by a line feed"),
        "{e}"
    );
}

#[test]
fn t_day_a_missing_dni_in_daylight_is_an_error_with_its_line() {
    let e = series_err(
        &format!("{HEADER}2019-01-01 07:00,,,95.6,113.7,,\n2019-01-01 08:00,NaN,7.4,84.2,121.7,16.3,90\n"),
        &trackers(),
    );
    assert_eq!(
        e,
        "s.csv:3:18: column 2 (dni): NaN is missing while the sun is up (solar_zenith < 90)"
    );
    let e = series_err(
        &format!("{HEADER}2019-01-01 08:00,5,-1,84.2,121.7,16.3,90\n"),
        &trackers(),
    );
    assert!(
        e.contains("column 3 (dhi): -1 is a negative irradiance"),
        "{e}"
    );
    let e = series_err(
        &format!("{HEADER}2019-01-01 08:00,5,1,84.2,121.7,,90\n"),
        &trackers(),
    );
    assert!(
        e.contains("column 6 (surface_tilt): NaN is not a tracker's tilt"),
        "{e}"
    );
    let e = series_err(
        &format!("{HEADER}2019-01-01 08:00,5,1,84.2,121.7,16,45\n"),
        &trackers(),
    );
    assert!(
        e.contains("column 7 (surface_azimuth): 45 does not face across the rows"),
        "{e}"
    );
    let e = series_err(
        &format!("{HEADER}2019-01-01 08:00,5,1,184.2,121.7,16,90\n"),
        &trackers(),
    );
    assert!(e.contains("is not a zenith angle"), "{e}");
}

#[test]
fn t_time_for_the_perez_sky() {
    // Fixed rows under the Perez sky: no rotation, but the date of each step.
    let mut perez = PvArray::uniform(
        3,
        5.0,
        1.5,
        2.0,
        Mounting::Fixed {
            tilt: 20.0,
            surface_azimuth: 180.0,
        },
    );
    perez.sky = Sky::Perez {
        horizon_band: 15.0,
        shade_front_horizon: false,
    };
    let e = series_err("dni,dhi,solar_zenith,solar_azimuth\n1,2,3,4\n", &perez);
    assert!(
        e.contains("the Perez sky needs the date of each step"),
        "{e}"
    );
    let e = series_err(
        "timestamp,dni,dhi,solar_zenith,solar_azimuth\n2019-02-30 10:00,1,2,3,4\n",
        &perez,
    );
    assert_eq!(e, "s.csv:2:1: column 1 (timestamp): '2019-02-30 10:00' has a day that its month does not have");
    let e = series_err(
        "timestamp,dni,dhi,solar_zenith,solar_azimuth\n10:00,1,2,3,4\n",
        &perez,
    );
    assert!(e.contains("is not a timestamp starting YYYY-MM-DD"), "{e}");
}

#[test]
fn a_tracker_step_whose_rows_overlap_is_refused_at_its_line_and_nothing_is_written() {
    let dir = crate::support::cli::temp_dir("pv-input", "overlap");
    let array = dir.join("a.json");
    let series = dir.join("s.csv");
    let out = dir.join("out.csv");
    let npy = dir.join("out.npy");
    // 2 m wide rows 2.2 m apart: flat they clear, at 40° they do not... they do; at
    // 85° rotation they would touch the ground: the row height is 0.9 m.
    std::fs::write(
        &array,
        GOOD.replace("\"gcr\": 0.3", "\"pitch\": 2.2")
            .replace("\"height\": 1.5", "\"height\": 0.9"),
    )
    .unwrap();
    std::fs::write(
        &series,
        "timestamp,dni,dhi,solar_zenith,solar_azimuth,tracker_theta\n2019-06-01 10:00,800,100,40,100,20\n2019-06-01 11:00,800,100,30,120,70\n",
    )
    .unwrap();
    let o = crate::support::cli::penumbra(&[
        "pv",
        array.to_str().unwrap(),
        series.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--npy",
        npy.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with(&format!("error: {}:3:1: step 1: row ", series.display()))
            && err.contains("reaches the ground"),
        "{err}"
    );
    assert!(!out.exists() && !npy.exists());
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(left.len(), 2, "only the inputs remain: {left:?}");
}

#[test]
fn a_malformed_array_is_one_located_error_line() {
    let dir = crate::support::cli::temp_dir("pv-input", "array");
    let array = dir.join("a.json");
    let series = dir.join("s.csv");
    std::fs::write(&array, GOOD.replace("\"width\": 2.0", "\"width\": 0")).unwrap();
    std::fs::write(
        &series,
        "dni,dhi,solar_zenith,solar_azimuth,tracker_theta\n1,1,30,100,0\n",
    )
    .unwrap();
    let o =
        crate::support::cli::penumbra(&["pv", array.to_str().unwrap(), series.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && o.stdout.is_empty());
    assert_eq!(
        err.trim_end(),
        format!(
            "error: {}:3:33: rows.width: 0 is not a length in (0, 1e6] m",
            array.display()
        )
    );
}
