//! The core's numerical tests on wasm32 (run by `wasm-pack test --node`): the same test bodies
//! as the native tests (`tests/common/`), not copies, plus the JS boundary of `src/wasm.rs`.
#![cfg(target_arch = "wasm32")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_test::wasm_bindgen_test;

#[wasm_bindgen_test]
fn quadrotor_tubes_are_tight_and_converge() {
    common::tightness::check("quadrotor-pair");
}

#[wasm_bindgen_test]
fn fixedwing_tubes_are_tight_and_converge() {
    common::tightness::check("fixedwing-pair");
}

#[wasm_bindgen_test]
fn quadrotor_pair_is_certified_after_exact_support_synthesis() {
    common::synthesis::check_paper_scenario("quadrotor-pair");
}

#[wasm_bindgen_test]
fn fixedwing_pair_is_certified_after_exact_support_synthesis() {
    common::synthesis::check_paper_scenario("fixedwing-pair");
}

#[wasm_bindgen_test]
fn the_interval_bound_holds_between_samples() {
    common::verifier::check_scenario("quadrotor-pair");
    common::verifier::check_scenario("fixedwing-pair");
}

#[wasm_bindgen_test]
fn the_least_clamped_diagonal_is_its_scalar_definition_bit_for_bit() {
    common::kernels::check_least_clamped_diagonal();
}

fn error_code(e: JsValue) -> String {
    js_sys::Reflect::get(&e, &"code".into()).unwrap().as_string().unwrap()
}

#[wasm_bindgen_test]
fn the_js_api_returns_typed_arrays_and_throws_coded_errors() {
    let result =
        reachguard::wasm::reach(common::scenario_text("fixedwing-pair").into(), JsValue::UNDEFINED).unwrap();
    let aircraft = js_sys::Array::from(&js_sys::Reflect::get(&result, &"aircraft".into()).unwrap());
    let external = js_sys::Reflect::get(&aircraft.get(0), &"external".into()).unwrap();
    assert!(external.is_instance_of::<js_sys::Float64Array>());
    let err = reachguard::wasm::reach("{\"horizon\": ".into(), JsValue::UNDEFINED).unwrap_err();
    assert_eq!(error_code(err), "malformed_json");
}
