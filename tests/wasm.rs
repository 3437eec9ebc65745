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

/// The models take `exp`, `sin`, `cos` and `atan2` from wasm32's standard library and natively
/// from the `libm` crate (src/dynamics/math.rs): the native and wasm builds agree bit for bit
/// only while the two are the same functions, which a toolchain's `compiler_builtins` could
/// change.
#[wasm_bindgen_test]
fn the_standard_librarys_transcendental_functions_are_libms() {
    let mut x = 1e-300_f64;
    let mut inputs =
        vec![0.0, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300, 710.0, -746.0];
    // Magnitudes from 1e-300 to 1e300 (the large-argument reduction of sin and cos included),
    // both signs, and a dense run over the angles the models meet.
    while x < 1e300 {
        inputs.extend([x, -x]);
        x *= 1.37;
    }
    inputs.extend((0..20_000).map(|i| (i as f64 - 10_000.0) * 3.7e-4));
    for &x in &inputs {
        assert_eq!(x.exp().to_bits(), libm::exp(x).to_bits(), "exp({x})");
        assert_eq!(x.sin().to_bits(), libm::sin(x).to_bits(), "sin({x})");
        assert_eq!(x.cos().to_bits(), libm::cos(x).to_bits(), "cos({x})");
        for y in [1.0, -0.3, 0.0, -0.0, 1e-8] {
            assert_eq!(x.atan2(y).to_bits(), libm::atan2(x, y).to_bits(), "atan2({x}, {y})");
        }
    }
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
