//! (module under construction)
pub mod can;
