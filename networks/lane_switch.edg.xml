<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="road" from="A" to="P" priority="1" numLanes="2" speed="8.33"/>
    <edge id="exit" from="P" to="B" priority="1" numLanes="1" speed="8.33"/>
</edges>
