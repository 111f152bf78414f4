<?xml version='1.0' encoding='utf-8'?>
<TS version="2.1" language="zh_CN">
<context>
    <name>ChangePane</name>
    <message>
        <location filename="../../gui/panes.py" line="225" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="225" />
        <source>swipe</source>
        <translation>卷帘</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="226" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="226" />
        <source>difference</source>
        <translation>差值</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="236" />
        <source>Auto (Otsu)</source>
        <translation>自动（Otsu）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="246" />
        <source>Apply weights</source>
        <translation>应用权重</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="255" />
        <source>id</source>
        <translation>编号</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="255" />
        <source>area m²</source>
        <translation>面积 m²</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="255" />
        <source>E</source>
        <translation>东坐标</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="255" />
        <source>N</source>
        <translation>北坐标</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="256" />
        <source>mean D</source>
        <translation>平均 D</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="256" />
        <source>review</source>
        <translation>核查</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="262" />
        <source>View</source>
        <translation>视图</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="267" />
        <source>Threshold D</source>
        <translation>阈值 D</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="268" />
        <source>Band weights</source>
        <translation>波段权重</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="269" />
        <source>Changed area</source>
        <translation>变化面积</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="270" />
        <source>Regions</source>
        <translation>变化区域</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="271" />
        <source>Legend</source>
        <translation>图例</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="274" />
        <source>Review</source>
        <translation>核查</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="275" />
        <source>No region selected.</source>
        <translation>未选择区域。</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="276" />
        <source>Previous</source>
        <translation>上一个</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="277" />
        <source>Next</source>
        <translation>下一个</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="279" />
        <source>(unreviewed)</source>
        <translation>（未核查）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="285" />
        <source>comment</source>
        <translation>备注</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="286" />
        <source>Save review</source>
        <translation>保存核查</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="293" />
        <source>Class</source>
        <translation>类别</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="294" />
        <source>Severity (1-3)</source>
        <translation>严重程度 (1-3)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="295" />
        <source>Comment</source>
        <translation>备注</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="313" />
        <source>erosion</source>
        <translation>冲刷侵蚀</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="313" />
        <source>scour</source>
        <translation>淘刷</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="313" />
        <source>deposition</source>
        <translation>淤积</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="314" />
        <source>rockfall / collapse</source>
        <translation>落石 / 坍塌</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="315" />
        <source>revetment or dike damage</source>
        <translation>护岸或丁坝损毁</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="316" />
        <source>vegetation</source>
        <translation>植被</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="316" />
        <source>water-level effect</source>
        <translation>水位影响</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="317" />
        <source>false alarm</source>
        <translation>误报</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="317" />
        <source>other</source>
        <translation>其他</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="357" />
        <source>{0:,.1f} m² ({1:.2f} % of the common coverage)</source>
        <translation>{0:,.1f} m²（占共同覆盖区的 {1:.2f} %）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="367" />
        <source>D above the threshold, light yellow to deep red:</source>
        <translation>高于阈值的 D，由浅黄到深红：</translation>
    </message>
</context>
<context>
    <name>FlightPathPane</name>
    <message>
        <location filename="../../gui/panes.py" line="97" />
        <source>Easting (m)</source>
        <translation>东坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="98" />
        <source>Northing (m)</source>
        <translation>北坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="101" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="102" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="106" />
        <source>Epoch</source>
        <translation>时相</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="125" />
        <source>raw POS</source>
        <translation>原始 POS</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="132" />
        <source>refined POS</source>
        <translation>优化后 POS</translation>
    </message>
</context>
<context>
    <name>LayersPane</name>
    <message>
        <location filename="../../gui/panes.py" line="32" />
        <location filename="../../gui/panes.py" line="80" />
        <source>Change map</source>
        <translation>变化图</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="32" />
        <location filename="../../gui/panes.py" line="80" />
        <source>Footprints</source>
        <translation>像片覆盖范围</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="32" />
        <location filename="../../gui/panes.py" line="80" />
        <source>DOMs (before/after)</source>
        <translation>正射影像（前/后）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="41" />
        <source>Up</source>
        <translation>上移</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="41" />
        <source>Down</source>
        <translation>下移</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="45" />
        <source>Opacity</source>
        <translation>不透明度</translation>
    </message>
</context>
<context>
    <name>MainWindow</name>
    <message>
        <location filename="../../gui/main_window.py" line="79" />
        <source>Waterway Inspector</source>
        <translation>航道巡检 Waterway Inspector</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="99" />
        <source>Layers</source>
        <translation>图层</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="100" />
        <source>Flight path</source>
        <translation>航线</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="101" />
        <source>Change</source>
        <translation>变化</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="102" />
        <source>EKF residuals</source>
        <translation>EKF 残差</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="103" />
        <source>Log</source>
        <translation>日志</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="141" />
        <source>E — N —</source>
        <translation>东 — 北 —</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="143" />
        <source>GSD —</source>
        <translation>地面分辨率 —</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="164" />
        <source>&amp;File</source>
        <translation>文件(&amp;F)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="165" />
        <source>&amp;New project</source>
        <translation>新建项目(&amp;N)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="166" />
        <source>&amp;Open project…</source>
        <translation>打开项目(&amp;O)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="167" />
        <source>&amp;Save project</source>
        <translation>保存项目(&amp;S)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="169" />
        <source>Add &amp;before survey…</source>
        <translation>添加前期航测(&amp;B)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="170" />
        <source>Add &amp;after survey…</source>
        <translation>添加后期航测(&amp;A)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="171" />
        <source>Open &amp;run folder…</source>
        <translation>打开运行目录(&amp;R)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="173" />
        <source>Export PDF &amp;report…</source>
        <translation>导出 PDF 报告(&amp;R)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="174" />
        <source>Export change &amp;polygons / GeoTIFF…</source>
        <translation>导出变化多边形 / GeoTIFF(&amp;P)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="175" />
        <source>Recent projects</source>
        <translation>最近的项目</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="178" />
        <source>&amp;Quit</source>
        <translation>退出(&amp;Q)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="179" />
        <source>&amp;Process</source>
        <translation>处理(&amp;P)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="180" />
        <source>&amp;Refine POS</source>
        <translation>优化 POS(&amp;R)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="181" />
        <source>Build &amp;DOMs</source>
        <translation>生成正射影像(&amp;D)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="182" />
        <source>Detect &amp;changes</source>
        <translation>变化检测(&amp;C)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="183" />
        <source>Run &amp;all</source>
        <translation>全部运行(&amp;A)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="184" />
        <source>&amp;Cancel</source>
        <translation>取消(&amp;C)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="185" />
        <source>&amp;View</source>
        <translation>视图(&amp;V)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="188" />
        <source>&amp;Help</source>
        <translation>帮助(&amp;H)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="189" />
        <source>&amp;About</source>
        <translation>关于(&amp;A)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="190" />
        <source>&amp;Keyboard shortcuts</source>
        <translation>快捷键(&amp;K)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="191" />
        <source>Main</source>
        <translation>主工具栏</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="221" />
        <source>Open project</source>
        <translation>打开项目</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="221" />
        <location filename="../../gui/main_window.py" line="249" />
        <source>Projects (*.wwi)</source>
        <translation>项目文件 (*.wwi)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="226" />
        <source>Open run folder</source>
        <translation>打开运行目录</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="248" />
        <source>Save project</source>
        <translation>保存项目</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="258" />
        <source>cannot save the project: {0}</source>
        <translation>无法保存项目：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="272" />
        <source>Image folder of the {0} survey</source>
        <translation>{0}航测的影像目录</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="284" />
        <source>A task is already running.</source>
        <translation>已有任务在运行。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="297" />
        <source>{0}: done</source>
        <translation>{0}：完成</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="305" />
        <source>{0}: failed</source>
        <translation>{0}：失败</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="311" />
        <source>{0}: cancelled</source>
        <translation>{0}：已取消</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="330" />
        <source>Add the before and the after survey first (File menu).</source>
        <translation>请先添加前期和后期航测（文件菜单）。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="357" />
        <source>GSD {0:.3f} m</source>
        <translation>地面分辨率 {0:.3f} m</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="463" />
        <source>Region {0} of {1} (id {2}, {3:.1f} m²)</source>
        <translation>第 {0} / {1} 个区域（编号 {2}，{3:.1f} m²）</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="530" />
        <source>E {0:,.1f}  N {1:,.1f}</source>
        <translation>东 {0:,.1f}  北 {1:,.1f}</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="540" />
        <location filename="../../gui/main_window.py" line="561" />
        <source>Open a run with a change map first.</source>
        <translation>请先打开含有变化图的运行目录。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="542" />
        <source>Export change polygons and rasters to</source>
        <translation>导出变化多边形和栅格到</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="563" />
        <source>Export PDF report</source>
        <translation>导出 PDF 报告</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="577" />
        <source>&lt;b&gt;Waterway Inspector {0}&lt;/b&gt;&lt;br&gt;EKF POS refinement, orthophoto mosaics and multi-band difference change detection for low-overlap UAV river surveys.</source>
        <translation>&lt;b&gt;航道巡检 {0}&lt;/b&gt;&lt;br&gt;基于扩展卡尔曼滤波的 POS 优化、正射影像拼接与多波段差分变化检测，适用于低重叠度无人机河道航测。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="582" />
        <source>F5 refine POS · F6 build DOMs · F7 detect changes · F9 run all · Esc cancel&lt;br&gt;Ctrl+O open · Ctrl+S save · Ctrl+P PDF report · Ctrl+E export changes&lt;br&gt;Swipe view: drag the divider, ← / → nudge it (Shift: ten times further)</source>
        <translation>F5 优化 POS · F6 生成正射影像 · F7 变化检测 · F9 全部运行 · Esc 取消&lt;br&gt;Ctrl+O 打开 · Ctrl+S 保存 · Ctrl+P PDF 报告 · Ctrl+E 导出变化&lt;br&gt;卷帘视图：拖动分隔线，← / → 微调（Shift：十倍步长）</translation>
    </message>
</context>
<context>
    <name>MapView</name>
    <message>
        <location filename="../../gui/mapview.py" line="48" />
        <source>Easting (m)</source>
        <translation>东坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="49" />
        <source>Northing (m)</source>
        <translation>北坐标 (m)</translation>
    </message>
</context>
<context>
    <name>ProgressWidget</name>
    <message>
        <location filename="../../gui/main_window.py" line="37" />
        <source>Ready</source>
        <translation>就绪</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="41" />
        <location filename="../../gui/main_window.py" line="58" />
        <location filename="../../gui/main_window.py" line="64" />
        <source>Cancel</source>
        <translation>取消</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="51" />
        <source>Cancelling…</source>
        <translation>正在取消…</translation>
    </message>
</context>
<context>
    <name>ResidualPane</name>
    <message>
        <location filename="../../gui/panes.py" line="158" />
        <source>innovation (px)</source>
        <translation>新息 (像素)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="160" />
        <source>NIS / dof</source>
        <translation>NIS / 自由度</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="161" />
        <source>exposure</source>
        <translation>曝光点</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="163" />
        <source>Select an exposure in the flight path.</source>
        <translation>请在航线中选择一个曝光点。</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="203" />
        <source>{0} #{1} {2}: innovation {3:.2f} px, NIS {4:.2f} (bound {5:.2f}), ties {6:.0f} used / {7:.0f} rejected, correction dE {8:+.2f} m dN {9:+.2f} m dyaw {10:+.2f}°</source>
        <translation>{0} #{1} {2}：新息 {3:.2f} 像素，NIS {4:.2f}（界限 {5:.2f}），连接点 使用 {6:.0f} / 剔除 {7:.0f}，改正 dE {8:+.2f} m dN {9:+.2f} m d偏航 {10:+.2f}°</translation>
    </message>
</context>
</TS>