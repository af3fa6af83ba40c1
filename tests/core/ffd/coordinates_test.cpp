// Tests of core/ffd/coordinates (being written).
