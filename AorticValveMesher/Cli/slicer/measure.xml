<?xml version="1.0" encoding="utf-8"?>
<executable>
  <category>Aortic Valve</category>
  <title>AVM Valve Measurements</title>
  <description><![CDATA[Clinical measurements of a template-layout valve mesh (fitted, predicted or the template): annulus diameters (minimum, maximum, area- and perimeter-derived) at the hinge plane, sinus and sinotubular junction diameters, commissure heights, intercommissural distances, leaflet geometric heights, free-edge lengths, effective and coaptation heights. The table is printed to the module's output; the JSON file holds every number.]]></description>
  <version>@AVM_VERSION@</version>
  <documentation-url></documentation-url>
  <license>BSD 3-Clause</license>
  <contributor>The AorticValveMesher developers</contributor>
  <acknowledgements><![CDATA[Definitions: Logic/include/avm/avm_measure.h of AorticValveMesher.]]></acknowledgements>
  <parameters>
    <label>Input and output</label>
    <description><![CDATA[The mesh to measure and where to write the numbers.]]></description>
    <geometry type="model" fileExtensions=".vtp,.vtk">
      <name>inputMesh</name>
      <index>0</index>
      <label>Quad mesh</label>
      <channel>input</channel>
      <description><![CDATA[Fitted, predicted or template quad mesh (template layout: fixed node ids).]]></description>
    </geometry>
    <file fileExtensions=".json">
      <name>measurementsJson</name>
      <longflag>json</longflag>
      <label>Measurements (JSON)</label>
      <channel>output</channel>
      <description><![CDATA[Every measure as JSON. Optional.]]></description>
    </file>
    <double>
      <name>contact</name>
      <longflag>contact</longflag>
      <label>Contact distance (mm)</label>
      <description><![CDATA[Leaflet-to-leaflet distance counted as contact for the coaptation height.]]></description>
      <default>1.0</default>
      <constraints>
        <minimum>0.01</minimum>
        <maximum>20</maximum>
        <step>0.1</step>
      </constraints>
    </double>
  </parameters>
</executable>
