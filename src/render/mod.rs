//! The deterministic CPU renderer: camera, fixed-point raster, shading, image encoding.
