<?xml version="1.0" encoding="UTF-8"?>
<!-- Both the main road and the ramp feed the one lane of main_out: the merge. -->
<connections>
    <connection from="main_in" to="main_out" fromLane="0" toLane="0"/>
    <connection from="ramp" to="main_out" fromLane="0" toLane="0"/>
</connections>
