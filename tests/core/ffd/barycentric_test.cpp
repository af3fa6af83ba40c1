// Tests of core/ffd/barycentric (being written).
