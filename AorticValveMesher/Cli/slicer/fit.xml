<?xml version="1.0" encoding="utf-8"?>
<executable>
  <category>Aortic Valve</category>
  <title>AVM Fit Quad Template</title>
  <description><![CDATA[Fits AorticValveMesher's structured quad template onto one patient's valve: the aortic root wall and three leaflet surfaces, the eight boundary curves and (optionally) the six landmarks (H0 H1 H2 C01 C12 C20), with the five stages of Algorithm 1 (affine, smoothing, boundary-constrained optimisation, interior relaxation, projection) and a quality stage that untangles and smooths corners without making a valid one invalid. Give a case folder, or the four surfaces and a folder of curves. The output is a quad mesh in the template layout (node i is the same anatomical place in every patient), in LPS millimetres.]]></description>
  <version>@AVM_VERSION@</version>
  <documentation-url></documentation-url>
  <license>BSD 3-Clause</license>
  <contributor>The AorticValveMesher developers</contributor>
  <acknowledgements><![CDATA[Method after Qian et al., Shape Deformation Networks for Automated Aortic Valve Finite Element Meshing from 3D CT Images. Uses VTK and Ceres Solver.]]></acknowledgements>
  <parameters>
    <label>Inputs</label>
    <description><![CDATA[The patient's segmentation: a case folder, or the surfaces one by one (these replace the case folder's).]]></description>
    <directory>
      <name>caseDir</name>
      <longflag>case</longflag>
      <label>Case folder</label>
      <channel>input</channel>
      <description><![CDATA[Folder with wall.vtp, leaflet0.vtp .. leaflet2.vtp, the eight curve files (wall_inflow, wall_outflow, leaflet{k}_attachment, leaflet{k}_free_edge .mrk.json) and optionally landmarks.mrk.json.]]></description>
    </directory>
    <geometry type="model" fileExtensions=".vtp,.vtk,.stl,.ply,.obj">
      <name>wall</name>
      <longflag>wall</longflag>
      <label>Wall surface</label>
      <channel>input</channel>
      <description><![CDATA[Aortic root wall (lumen) surface; replaces the case folder's wall.vtp.]]></description>
    </geometry>
    <geometry type="model" fileExtensions=".vtp,.vtk,.stl,.ply,.obj">
      <name>leaflet0</name>
      <longflag>leaflet0</longflag>
      <label>Leaflet 0 surface</label>
      <channel>input</channel>
      <description><![CDATA[Surface of leaflet 0; replaces the case folder's leaflet0.vtp.]]></description>
    </geometry>
    <geometry type="model" fileExtensions=".vtp,.vtk,.stl,.ply,.obj">
      <name>leaflet1</name>
      <longflag>leaflet1</longflag>
      <label>Leaflet 1 surface</label>
      <channel>input</channel>
      <description><![CDATA[Surface of leaflet 1; replaces the case folder's leaflet1.vtp.]]></description>
    </geometry>
    <geometry type="model" fileExtensions=".vtp,.vtk,.stl,.ply,.obj">
      <name>leaflet2</name>
      <longflag>leaflet2</longflag>
      <label>Leaflet 2 surface</label>
      <channel>input</channel>
      <description><![CDATA[Surface of leaflet 2; replaces the case folder's leaflet2.vtp.]]></description>
    </geometry>
    <directory>
      <name>curvesDir</name>
      <longflag>curves_dir</longflag>
      <label>Curves folder</label>
      <channel>input</channel>
      <description><![CDATA[Folder of the eight boundary curves (.mrk.json) instead of the case folder's.]]></description>
    </directory>
    <pointfile fileExtensions=".mrk.json" coordinateSystem="lps">
      <name>landmarks</name>
      <longflag>landmarks</longflag>
      <label>Landmarks</label>
      <channel>input</channel>
      <description><![CDATA[Markups point list with the labels H0 H1 H2 C01 C12 C20 (hinges and commissures); replaces the case folder's landmarks.mrk.json.]]></description>
    </pointfile>
    <geometry type="model" fileExtensions=".vtp,.vtk">
      <name>templateMesh</name>
      <longflag>template</longflag>
      <label>Template</label>
      <channel>input</channel>
      <description><![CDATA[Quad template; empty: the shipped Resources/Templates/avm_template_default.vtp.]]></description>
    </geometry>
  </parameters>
  <parameters>
    <label>Outputs</label>
    <description><![CDATA[The fitted quad mesh and the optimiser's log.]]></description>
    <geometry type="model" fileExtensions=".vtp">
      <name>outputMesh</name>
      <longflag>out</longflag>
      <label>Fitted mesh</label>
      <channel>output</channel>
      <description><![CDATA[Fitted quad mesh (template layout, LPS mm) with the template's arrays: ComponentId, node sets, landmarks.]]></description>
    </geometry>
    <file fileExtensions=".jsonl">
      <name>progressLog</name>
      <longflag>log</longflag>
      <label>Progress log</label>
      <channel>output</channel>
      <description><![CDATA[JSON lines, one per iteration: stage, cost terms, mean distance, elapsed seconds. Optional.]]></description>
    </file>
  </parameters>
</executable>
