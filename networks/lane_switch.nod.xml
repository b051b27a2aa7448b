<?xml version="1.0" encoding="UTF-8"?>
<!-- A straight two-lane road whose right lane ends at node P (a lane drop): the ego, in the right
     lane, must switch into the human's (left) lane before P. Rebuild with `python networks/build.py`. -->
<nodes>
    <node id="A" x="0.0" y="0.0" type="dead_end"/>
    <node id="P" x="200.0" y="0.0" type="priority"/>
    <node id="B" x="300.0" y="0.0" type="dead_end"/>
</nodes>
