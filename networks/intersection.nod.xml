<?xml version="1.0" encoding="UTF-8"?>
<!-- Unsignalised four-arm crossing. The ego drives west -> east on the priority road, the human
     south -> north on the minor road; both go straight. Rebuild with `python networks/build.py`. -->
<nodes>
    <node id="C" x="0.0" y="0.0" type="priority"/>
    <node id="W" x="-100.0" y="0.0" type="dead_end"/>
    <node id="E" x="100.0" y="0.0" type="dead_end"/>
    <node id="S" x="0.0" y="-100.0" type="dead_end"/>
    <node id="N" x="0.0" y="100.0" type="dead_end"/>
</nodes>
