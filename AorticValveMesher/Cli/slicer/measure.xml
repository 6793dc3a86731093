<?xml version="1.0" encoding="utf-8"?>
<executable>
  <category>Aortic Valve</category>
  <title>AVM Valve Measurements</title>
  <description><![CDATA[Clinical measurements of a template-layout valve mesh (fitted, predicted or the template): annulus diameters (minimum, maximum, area- and perimeter-derived) at the hinge plane, sinus and sinotubular junction diameters, commissure heights, intercommissural distances, leaflet geometric heights, free-edge lengths, effective heights, open or closed, and coaptation heights of a closed valve. A measure the mesh cannot give (a wall that stops short of a measuring plane) is nan here and its reason is in the table and the JSON. The table is printed to the module's output; the JSON file holds every number.]]></description>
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
  <parameters>
    <label>Results</label>
    <description><![CDATA[The main measures, shown in the module panel after a run (Slicer's return parameters).]]></description>
    <double>
      <name>annulusMinDiameter</name>
      <label>Annulus min diameter (mm)</label>
      <channel>output</channel>
      <description><![CDATA[Smallest diameter of the annulus at the hinge plane.]]></description>
      <default>0</default>
    </double>
    <double>
      <name>annulusMaxDiameter</name>
      <label>Annulus max diameter (mm)</label>
      <channel>output</channel>
      <description><![CDATA[Largest diameter of the annulus at the hinge plane.]]></description>
      <default>0</default>
    </double>
    <double>
      <name>annulusAreaDiameter</name>
      <label>Annulus area-derived diameter (mm)</label>
      <channel>output</channel>
      <description><![CDATA[Diameter of the circle with the annulus area.]]></description>
      <default>0</default>
    </double>
    <double>
      <name>annulusPerimeterDiameter</name>
      <label>Annulus perimeter-derived diameter (mm)</label>
      <channel>output</channel>
      <description><![CDATA[Diameter of the circle with the annulus perimeter.]]></description>
      <default>0</default>
    </double>
    <double>
      <name>sinusDiameter</name>
      <label>Sinus diameter (mm)</label>
      <channel>output</channel>
      <description><![CDATA[Mean of the three sinus diameters.]]></description>
      <default>0</default>
    </double>
    <double>
      <name>stjDiameter</name>
      <label>STJ diameter (mm)</label>
      <channel>output</channel>
      <description><![CDATA[Area-derived diameter of the sinotubular junction at commissure level.]]></description>
      <default>0</default>
    </double>
    <double-vector>
      <name>commissureHeights</name>
      <label>Commissure heights (mm)</label>
      <channel>output</channel>
      <description><![CDATA[C01, C12, C20 above the hinge plane.]]></description>
      <default>0,0,0</default>
    </double-vector>
    <double-vector>
      <name>geometricHeights</name>
      <label>Geometric heights (mm)</label>
      <channel>output</channel>
      <description><![CDATA[Leaflets 0, 1, 2.]]></description>
      <default>0,0,0</default>
    </double-vector>
    <double-vector>
      <name>effectiveHeights</name>
      <label>Effective heights (mm)</label>
      <channel>output</channel>
      <description><![CDATA[Leaflets 0, 1, 2.]]></description>
      <default>0,0,0</default>
    </double-vector>
    <double-vector>
      <name>coaptationHeights</name>
      <label>Coaptation heights (mm)</label>
      <channel>output</channel>
      <description><![CDATA[Leaflets 0, 1, 2, closed valves only (nan for an open one); 0 where a leaflet does not coapt.]]></description>
      <default>0,0,0</default>
    </double-vector>
    <boolean>
      <name>closed</name>
      <label>Valve closed</label>
      <channel>output</channel>
      <description><![CDATA[The widest passage between the leaflets seen along the valve axis is under 6 mm (avm_measure.h).]]></description>
      <default>false</default>
    </boolean>
  </parameters>
</executable>
