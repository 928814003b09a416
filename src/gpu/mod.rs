//! The wgpu compute path: skinning, raster and shading as compute shaders.
