//! The models' transcendental functions: libm's on every target, so that the native and the wasm
//! builds compute the same trims and models bit for bit (glibc and libm differ in ulps). In wasm32
//! the standard library's functions are libm's already (`compiler_builtins` carries libm), so the
//! module calls those and holds one copy of them instead of two (3.2 KB less gzipped).

/// `e^x`.
#[cfg(target_arch = "wasm32")]
pub fn exp(x: f64) -> f64 {
    x.exp()
}

/// `sin x`.
#[cfg(target_arch = "wasm32")]
pub fn sin(x: f64) -> f64 {
    x.sin()
}

/// `cos x`.
#[cfg(target_arch = "wasm32")]
pub fn cos(x: f64) -> f64 {
    x.cos()
}

/// The angle of `(x, y)`, in `(-pi, pi]`.
#[cfg(target_arch = "wasm32")]
pub fn atan2(y: f64, x: f64) -> f64 {
    y.atan2(x)
}

#[cfg(not(target_arch = "wasm32"))]
pub use libm::{atan2, cos, exp, sin};
