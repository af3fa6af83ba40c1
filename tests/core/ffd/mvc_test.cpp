// Tests of core/ffd/mvc (being written).
