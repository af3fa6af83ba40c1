// Tests of core/ffd/harmonic (being written).
