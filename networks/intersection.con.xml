<?xml version="1.0" encoding="UTF-8"?>
<!-- The two straight movements the scenario uses, stated explicitly; netconvert adds the turns. -->
<connections>
    <connection from="W2C" to="C2E" fromLane="0" toLane="0"/>
    <connection from="S2C" to="C2N" fromLane="0" toLane="0"/>
</connections>
