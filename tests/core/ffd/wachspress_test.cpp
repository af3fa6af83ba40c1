// Tests of core/ffd/wachspress (being written).
