// Tests of core/ffd/lattice (being written).
