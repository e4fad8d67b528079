//! Closed-form materials implementing [`crate::material::BatchMaterial`].

pub mod linear_elastic;
