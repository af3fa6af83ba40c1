// Tests of core/ffd/cage (being written).
