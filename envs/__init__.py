"""Thin Python glue for the engines flowbench drives from Rust (one module per engine)."""
