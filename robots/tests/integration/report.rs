//! The `cairn dyn` and `cairn check-urdf` reports, driven as pure functions, and the
//! dyn_report example run as a program.

use cairn_robots::report::{check_urdf_json, check_urdf_report, dyn_report, DynReportError, DynSample, DynStates};
use cairn_robots::{load_urdf_file, Data};
use crate::common::*;

fn states_in_order(model: &cairn_robots::Model, names: &[String], seed: u64) -> (DynStates, Vec<f64>, Vec<f64>, Vec<f64>) {
    let (q, v, a) = random_state(model, seed);
    // Re-express the model-order state in the order `names` gives.
    let mut qu = q[..7].to_vec();
    let mut vu = v[..6].to_vec();
    let mut au = a[..6].to_vec();
    let mut tau = Vec::new();
    for (k, n) in names.iter().enumerate() {
        let b = &model.bodies[model.body_of_joint(n).unwrap()];
        qu.push(q[b.idx_q]);
        vu.push(v[b.idx_v]);
        au.push(a[b.idx_v]);
        tau.push(k as f64 - 3.0);
    }
    let states = DynStates {
        joint_names: names.to_vec(),
        feet: vec!["fl_foot".into(), "hr_shank".into()],
        samples: vec![DynSample { q: qu, v: vu, a: au, tau }],
    };
    (states, q, v, a)
}

#[test]
fn dyn_report_in_reversed_joint_order_is_the_model_order_report_permuted() {
    let model = llama();
    let names: Vec<String> = model.joint_names().iter().map(|s| s.to_string()).collect();
    let reversed: Vec<String> = names.iter().rev().cloned().collect();
    let (s1, _, _, _) = states_in_order(&model, &names, 3);
    let (s2, q, v, a) = states_in_order(&model, &reversed, 3);
    let r1 = &dyn_report(&model, &s1).unwrap().samples[0];
    let r2 = &dyn_report(&model, &s2).unwrap().samples[0];
    let nv = model.nv;
    // User index k in reversed order is model index perm(k).
    let perm = |k: usize| if k < 6 { k } else { nv - 1 - (k - 6) };
    for r in 0..nv {
        assert_eq!(r2.rnea[r], {
            let mut d = Data::new(&model);
            cairn_robots::rnea::rnea(&model, &mut d, &q, &v, &a).unwrap();
            d.tau[perm(r)]
        });
        assert_eq!(r2.nle[r], r1.nle[perm(r)]);
        for c in 0..nv {
            assert_eq!(r2.M[r][c], r1.M[perm(r)][perm(c)]);
        }
    }
    for row in 0..6 {
        for c in 0..nv {
            assert_eq!(r2.Ag[row][c], r1.Ag[row][perm(c)]);
        }
    }
    assert_eq!(r2.feet[0].J_lin[2][perm(8)], r1.feet[0].J_lin[2][8]);
    assert_eq!(r2.com, r1.com);
    assert_eq!(r2.feet[1].name, "hr_shank");
}

#[test]
fn dyn_report_aba_uses_the_given_joint_torques_with_zero_base_wrench() {
    let model = llama();
    let names: Vec<String> = model.joint_names().iter().map(|s| s.to_string()).collect();
    let (s, q, v, _) = states_in_order(&model, &names, 5);
    let r = &dyn_report(&model, &s).unwrap().samples[0];
    let mut tau = vec![0.0; 6];
    tau.extend_from_slice(&s.samples[0].tau);
    let mut d = Data::new(&model);
    cairn_robots::rnea::rnea(&model, &mut d, &q, &v, &r.aba).unwrap();
    assert_close("rnea(aba) vs [0; tau]", d.tau.as_slice(), &tau, IDENTITY_TOL);
}

#[test]
fn dyn_report_errors_name_the_joint_or_foot() {
    let model = llama();
    let mut names: Vec<String> = model.joint_names().iter().map(|s| s.to_string()).collect();
    let (mut s, _, _, _) = states_in_order(&model, &names, 1);
    s.feet = vec!["nose".into()];
    assert_eq!(dyn_report(&model, &s).unwrap_err().to_string(), "feet[0] = `nose` is neither a frame nor a link of the model");
    names.pop();
    let (s, _, _, _) = states_in_order(&model, &names, 1);
    let err = dyn_report(&model, &s).unwrap_err();
    assert!(matches!(&err, DynReportError::MissingJoint { name } if name == "hr_knee"), "{err}");
    let (mut s, _, _, _) = states_in_order(&model, &model.joint_names().iter().map(|s| s.to_string()).collect::<Vec<_>>(), 1);
    s.samples[0].v.pop();
    assert_eq!(dyn_report(&model, &s).unwrap_err().to_string(), "samples[0].v has length 17, expected 18");
}

#[test]
fn dyn_states_with_an_unknown_key_are_rejected() {
    let err = serde_json::from_str::<DynStates>(r#"{"joint_names": [], "feet": [], "samples": [], "extra": 1}"#).unwrap_err();
    assert!(err.to_string().contains("extra"), "{err}");
}

#[test]
fn check_urdf_report_lists_tree_masses_limits_and_findings() {
    let path = robots_dir().join("fixtures/triangle.urdf");
    let report = check_urdf_report("triangle.urdf", &load_urdf_file(&path));
    assert!(report.ok);
    assert!(report.text.contains("total mass 6.200000 kg"), "{}", report.text);
    assert!(report.text.contains("revolute `hip` axis [0.000000, 1.000000, 0.000000], position [-1, 1] rad"), "{}", report.text);
    assert!(report.text.contains("merged links [\"camera_link\"]"), "{}", report.text);
    assert!(report.text.contains("findings: none"), "{}", report.text);
    // The merged base body: 5 kg at the origin plus 0.2 kg at (0.3, 0, 0.1).
    assert!(report.text.contains("base via free-flyer `root_joint`: mass 5.200000 kg, com [0.011538, 0.000000, 0.003846] m, principal moments ["), "{}", report.text);
}

#[test]
fn check_urdf_report_of_a_broken_urdf_is_not_ok_and_names_the_element() {
    let path = robots_dir().join("fixtures/missing_link.urdf");
    let report = check_urdf_report("missing_link.urdf", &load_urdf_file(&path));
    assert!(!report.ok);
    assert_eq!(report.text, "missing_link.urdf: error: joint `knee` names child link `shank`, which does not exist\n");
}

#[test]
fn dyn_report_example_prints_the_same_report_as_the_library() {
    let example = example_binary("dyn_report");
    let model = a1();
    let names: Vec<String> = model.joint_names().iter().map(|s| s.to_string()).collect();
    let (q, v, a) = random_state(&model, 8);
    let states = DynStates {
        joint_names: names,
        feet: vec!["FR_foot".into()],
        samples: vec![DynSample { q, v, a, tau: vec![1.0; 12] }],
    };
    let path = std::env::temp_dir().join(format!("cairn-dyn-states-{}.json", std::process::id()));
    std::fs::write(&path, serde_json::to_string(&states).unwrap()).unwrap();
    let urdf = robots_dir().join("fixtures/a1.urdf");
    let out = std::process::Command::new(&example).arg(&urdf).arg(&path).output().unwrap();
    std::fs::remove_file(&path).unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let printed: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let expected = serde_json::to_value(dyn_report(&model, &states).unwrap()).unwrap();
    // Same numbers up to round-off: the example and this test are separate compilations, so
    // inlining and FMA contraction may differ in the last bit.
    json_close("", &printed, &expected);
}

fn json_close(path: &str, a: &serde_json::Value, b: &serde_json::Value) {
    use serde_json::Value as V;
    match (a, b) {
        (V::Number(x), V::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{path}: {x} vs {y}");
        }
        (V::Array(x), V::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}: lengths differ");
            for (k, (x, y)) in x.iter().zip(y).enumerate() {
                json_close(&format!("{path}[{k}]"), x, y);
            }
        }
        (V::Object(x), V::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>(), "{path}: keys differ");
            for (k, x) in x {
                json_close(&format!("{path}.{k}"), x, &y[k]);
            }
        }
        _ => assert_eq!(a, b, "{path}"),
    }
}

#[test]
fn check_urdf_json_carries_bodies_limits_and_findings_for_scripts() {
    let path = robots_dir().join("fixtures/dummy_base.urdf");
    let j = check_urdf_json("dummy_base.urdf", &load_urdf_file(&path));
    assert_eq!(j["ok"], true);
    assert_eq!(j["nv"], 7);
    assert_eq!(j["bodies"][1]["joint"], "hip");
    assert_eq!(j["bodies"][1]["parent_link"], "base_link");
    assert_eq!(j["bodies"][1]["limits"]["upper"], 1.0);
    assert_eq!(j["findings"][0]["element"], "link `base_link`");
    assert_eq!(j["findings"][0]["kind"], "ZeroMoment");
    assert_eq!(j["bodies"][0]["principal_moments_kg_m2"].as_array().unwrap().len(), 3);
    let broken = check_urdf_json("cycle.urdf", &load_urdf_file(robots_dir().join("fixtures/cycle.urdf")));
    assert_eq!(broken["ok"], false);
    assert!(broken["error"].as_str().unwrap().contains("cycle"), "{broken}");
}
