<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="main_in" from="A" to="M" priority="2" numLanes="1" speed="8.33"/>
    <edge id="ramp" from="Q" to="M" priority="1" numLanes="1" speed="8.33"/>
    <edge id="main_out" from="M" to="B" priority="2" numLanes="1" speed="8.33"/>
</edges>
