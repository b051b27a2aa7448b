<?xml version="1.0" encoding="UTF-8"?>
<!-- Only the left lane (index 1) continues; the right lane (index 0) ends at P. -->
<connections>
    <delete from="road" to="exit" fromLane="0" toLane="0"/>
    <connection from="road" to="exit" fromLane="1" toLane="0"/>
</connections>
