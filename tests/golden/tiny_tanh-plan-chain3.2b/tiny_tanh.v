// golden case tiny_tanh-plan-chain3.2b
// Model tiny_tanh (hash 33db28c2186c470f), target xc7z020clg400-1, scheduled for 200 MHz.
// LATENCY = 13 cycles, II = 9 cycle(s): a vector taken at cycle t (in_valid && in_ready)
// appears at t + LATENCY with out_valid high; a new vector can be taken every II cycles.
// in_data: 2 x Q6.3 (6 bits each, element 0 in the least significant bits).
// out_data: 1 x Q10.6 (10 bits each, element 0 in the least significant bits).
`timescale 1ns / 1ps
`default_nettype none
module tiny_tanh (
    input  wire                  clk,
    input  wire                  rst,
    input  wire                  in_valid,
    output wire                  in_ready,
    input  wire [11:0] in_data,
    output reg                   out_valid,
    output wire [9:0] out_data
);
    // ---- valid pipe: tap k is high k cycles after a vector was taken ----
    wire n_accept = in_valid & in_ready;
    reg [12:1] n_vp;
    reg [3:0] n_ph1_9;
    always @(posedge clk) begin
        if (rst) n_vp <= 12'd0;
        else n_vp <= {n_vp[11:1], n_accept};
    end
    always @(posedge clk)
        if (rst) n_ph1_9 <= 4'd0;
        else if (n_vp[1]) n_ph1_9 <= 4'd1;
        else if (n_ph1_9 == 4'd0 || n_ph1_9 == 4'd8) n_ph1_9 <= 4'd0;
        else n_ph1_9 <= n_ph1_9 + 4'd1;
    assign in_ready = ~rst & ~(|n_vp[8:1]);
    always @(posedge clk) begin
        if (rst) out_valid <= 1'b0;
        else out_valid <= n_vp[12];
    end

    // ---- datapath ----
    wire signed [5:0] n0_in0 = in_data[5:0];
    reg signed [5:0] n1_in0_q;
    always @(posedge clk) if (rst) n1_in0_q <= 6'd0; else if (n_accept) n1_in0_q <= n0_in0;
    wire signed [5:0] n2_in1 = in_data[11:6];
    reg signed [5:0] n3_in1_q;
    always @(posedge clk) if (rst) n3_in1_q <= 6'd0; else if (n_accept) n3_in1_q <= n2_in1;
    wire [3:0] n4_fc1_phase = n_ph1_9;
    wire signed [7:0] n5_fc1_fc2_d0_xm = ({8{n_vp[1]}} & {{2{n1_in0_q[5]}}, n1_in0_q}) | ({8{n_vp[2]}} & {{2{n3_in1_q[5]}}, n3_in1_q}) | ({8{n_vp[8]}} & n52_fc1_tanh_y0);
    reg signed [7:0] n6_fc1_fc2_d0_xr;
    always @(posedge clk) if (rst) n6_fc1_fc2_d0_xr <= 8'd0; else n6_fc1_fc2_d0_xr <= n5_fc1_fc2_d0_xm;
    wire signed [5:0] n7_fc1_fc2_d0_wr;
    tiny_tanh_rom0 u_n7_fc1_fc2_d0_wr (.clk(clk), .en(1'b1), .addr(n4_fc1_phase), .q(n7_fc1_fc2_d0_wr));
    wire signed [11:0] n8_fc1_fc2_d0_m = $signed({{4{n6_fc1_fc2_d0_xr[7]}}, n6_fc1_fc2_d0_xr}) * $signed({{6{n7_fc1_fc2_d0_wr[5]}}, n7_fc1_fc2_d0_wr});
    wire signed [0:0] n9_fc1_fc2_d0_b0_0 = $signed(1'h0);
    wire signed [10:0] n10_fc1_fc2_d0_b1_0 = $signed(11'h200);
    wire [0:0] n11_fc1_fc2_d0_one = 1'h1;
    wire [0:0] n12_fc1_fc2_d0_startm = ({1{(n_vp[1] | n_vp[8])}} & n11_fc1_fc2_d0_one);
    reg [0:0] n13_fc1_fc2_d0_start;
    always @(posedge clk) if (rst) n13_fc1_fc2_d0_start <= 1'd0; else n13_fc1_fc2_d0_start <= $signed(n12_fc1_fc2_d0_startm);
    wire signed [10:0] n14_fc1_fc2_d0_biasm = ({11{n_vp[1]}} & {{10{n9_fc1_fc2_d0_b0_0[0]}}, n9_fc1_fc2_d0_b0_0}) | ({11{n_vp[8]}} & n10_fc1_fc2_d0_b1_0);
    reg signed [10:0] n15_fc1_fc2_d0_bias;
    always @(posedge clk) if (rst) n15_fc1_fc2_d0_bias <= 11'd0; else n15_fc1_fc2_d0_bias <= n14_fc1_fc2_d0_biasm;
    wire signed [13:0] n16_fc1_fc2_d0_fb = n13_fc1_fc2_d0_start ? {{3{n15_fc1_fc2_d0_bias[10]}}, n15_fc1_fc2_d0_bias} : n18_fc1_fc2_d0_acc;
    wire signed [13:0] n17_fc1_fc2_d0_s = $signed({{2{n8_fc1_fc2_d0_m[11]}}, n8_fc1_fc2_d0_m}) + n16_fc1_fc2_d0_fb;
    reg signed [13:0] n18_fc1_fc2_d0_acc;
    always @(posedge clk) if (rst) n18_fc1_fc2_d0_acc <= 14'd0; else n18_fc1_fc2_d0_acc <= n17_fc1_fc2_d0_s;
    wire signed [13:0] n19_fc1_fc2_d0_r1_q = n18_fc1_fc2_d0_acc;
    wire signed [10:0] n19_fc1_fc2_d0_r1 = n19_fc1_fc2_d0_r1_q[10:0];
    wire n19_fc1_fc2_d0_r1_q_unused = &{1'b0, n19_fc1_fc2_d0_r1_q[13:11]};
    wire signed [13:0] n20_fc1_fc2_d0_r2_x = n18_fc1_fc2_d0_acc;
    wire signed [6:0] n20_fc1_fc2_d0_r2_q = $signed(n20_fc1_fc2_d0_r2_x[13:7]);
    wire n20_fc1_fc2_d0_r2_x_unused = &{1'b0, n20_fc1_fc2_d0_r2_x[6:0]};
    wire signed [9:0] n20_fc1_fc2_d0_r2 = $signed({{3{n20_fc1_fc2_d0_r2_q[6]}}, n20_fc1_fc2_d0_r2_q});
    wire signed [7:0] n21_fc1_fc2_d1_xm = ({8{n_vp[1]}} & {{2{n1_in0_q[5]}}, n1_in0_q}) | ({8{n_vp[2]}} & {{2{n3_in1_q[5]}}, n3_in1_q}) | ({8{n_vp[8]}} & n57_fc1_tanh_y1) | ({8{n_vp[9]}} & n53_fc1_tanh_y2);
    reg signed [7:0] n22_fc1_fc2_d1_xr;
    always @(posedge clk) if (rst) n22_fc1_fc2_d1_xr <= 8'd0; else n22_fc1_fc2_d1_xr <= n21_fc1_fc2_d1_xm;
    wire signed [6:0] n23_fc1_fc2_d1_wr;
    tiny_tanh_rom1 u_n23_fc1_fc2_d1_wr (.clk(clk), .en(1'b1), .addr(n4_fc1_phase), .q(n23_fc1_fc2_d1_wr));
    wire signed [12:0] n24_fc1_fc2_d1_m = $signed({{5{n22_fc1_fc2_d1_xr[7]}}, n22_fc1_fc2_d1_xr}) * $signed({{6{n23_fc1_fc2_d1_wr[6]}}, n23_fc1_fc2_d1_wr});
    wire signed [5:0] n25_fc1_fc2_d1_b0_1 = $signed(6'h10);
    wire signed [5:0] n26_fc1_fc2_d1_biasm = ({6{n_vp[1]}} & n25_fc1_fc2_d1_b0_1) | ({6{n_vp[8]}} & {{5{n9_fc1_fc2_d0_b0_0[0]}}, n9_fc1_fc2_d0_b0_0});
    reg signed [5:0] n27_fc1_fc2_d1_bias;
    always @(posedge clk) if (rst) n27_fc1_fc2_d1_bias <= 6'd0; else n27_fc1_fc2_d1_bias <= n26_fc1_fc2_d1_biasm;
    wire signed [13:0] n28_fc1_fc2_d1_fb = n13_fc1_fc2_d0_start ? {{8{n27_fc1_fc2_d1_bias[5]}}, n27_fc1_fc2_d1_bias} : n30_fc1_fc2_d1_acc;
    wire signed [13:0] n29_fc1_fc2_d1_s = $signed({{1{n24_fc1_fc2_d1_m[12]}}, n24_fc1_fc2_d1_m}) + n28_fc1_fc2_d1_fb;
    reg signed [13:0] n30_fc1_fc2_d1_acc;
    always @(posedge clk) if (rst) n30_fc1_fc2_d1_acc <= 14'd0; else n30_fc1_fc2_d1_acc <= n29_fc1_fc2_d1_s;
    wire signed [13:0] n31_fc1_fc2_d1_r1_q = n30_fc1_fc2_d1_acc;
    wire signed [10:0] n31_fc1_fc2_d1_r1 = n31_fc1_fc2_d1_r1_q[10:0];
    wire n31_fc1_fc2_d1_r1_q_unused = &{1'b0, n31_fc1_fc2_d1_r1_q[13:11]};
    wire signed [13:0] n32_fc1_fc2_d1_r2_x = n30_fc1_fc2_d1_acc;
    wire signed [6:0] n32_fc1_fc2_d1_r2_q = $signed(n32_fc1_fc2_d1_r2_x[13:7]);
    wire n32_fc1_fc2_d1_r2_x_unused = &{1'b0, n32_fc1_fc2_d1_r2_x[6:0]};
    wire signed [9:0] n32_fc1_fc2_d1_r2 = $signed({{3{n32_fc1_fc2_d1_r2_q[6]}}, n32_fc1_fc2_d1_r2_q});
    wire signed [7:0] n33_fc1_fc2_d2_xm = ({8{n_vp[1]}} & {{2{n1_in0_q[5]}}, n1_in0_q}) | ({8{n_vp[2]}} & {{2{n3_in1_q[5]}}, n3_in1_q});
    reg signed [7:0] n34_fc1_fc2_d2_xr;
    always @(posedge clk) if (rst) n34_fc1_fc2_d2_xr <= 8'd0; else n34_fc1_fc2_d2_xr <= n33_fc1_fc2_d2_xm;
    wire signed [5:0] n35_fc1_fc2_d2_wr;
    tiny_tanh_rom2 u_n35_fc1_fc2_d2_wr (.clk(clk), .en(1'b1), .addr(n4_fc1_phase), .q(n35_fc1_fc2_d2_wr));
    wire signed [12:0] n36_fc1_fc2_d2_m = $signed({{5{n34_fc1_fc2_d2_xr[7]}}, n34_fc1_fc2_d2_xr}) * $signed({{7{n35_fc1_fc2_d2_wr[5]}}, n35_fc1_fc2_d2_wr});
    wire signed [6:0] n37_fc1_fc2_d2_b0_2 = $signed(7'h40);
    wire [0:0] n38_fc1_fc2_d2_startm = ({1{n_vp[1]}} & n11_fc1_fc2_d0_one);
    reg [0:0] n39_fc1_fc2_d2_start;
    always @(posedge clk) if (rst) n39_fc1_fc2_d2_start <= 1'd0; else n39_fc1_fc2_d2_start <= $signed(n38_fc1_fc2_d2_startm);
    wire signed [10:0] n40_fc1_fc2_d2_fb = n39_fc1_fc2_d2_start ? {{4{n37_fc1_fc2_d2_b0_2[6]}}, n37_fc1_fc2_d2_b0_2} : n42_fc1_fc2_d2_acc;
    wire signed [10:0] n41_fc1_fc2_d2_s = $signed(n36_fc1_fc2_d2_m[10:0]) + n40_fc1_fc2_d2_fb;
    reg signed [10:0] n42_fc1_fc2_d2_acc;
    always @(posedge clk) if (rst) n42_fc1_fc2_d2_acc <= 11'd0; else n42_fc1_fc2_d2_acc <= n41_fc1_fc2_d2_s;
    wire signed [10:0] n43_fc1_fc2_d2_r1_q = n42_fc1_fc2_d2_acc;
    wire signed [10:0] n43_fc1_fc2_d2_r1 = n43_fc1_fc2_d2_r1_q[10:0];
    wire signed [10:0] n44_fc1_fc2_d2_r2_x = n42_fc1_fc2_d2_acc;
    wire signed [3:0] n44_fc1_fc2_d2_r2_q = $signed(n44_fc1_fc2_d2_r2_x[10:7]);
    wire n44_fc1_fc2_d2_r2_x_unused = &{1'b0, n44_fc1_fc2_d2_r2_x[6:0]};
    wire signed [9:0] n44_fc1_fc2_d2_r2 = $signed({{6{n44_fc1_fc2_d2_r2_q[3]}}, n44_fc1_fc2_d2_r2_q});
    reg signed [10:0] n45_fc1_y0;
    always @(posedge clk) if (rst) n45_fc1_y0 <= 11'd0; else if (n_vp[4]) n45_fc1_y0 <= n19_fc1_fc2_d0_r1;
    reg signed [10:0] n46_fc1_y1;
    always @(posedge clk) if (rst) n46_fc1_y1 <= 11'd0; else if (n_vp[4]) n46_fc1_y1 <= n31_fc1_fc2_d1_r1;
    reg signed [10:0] n47_fc1_y2;
    always @(posedge clk) if (rst) n47_fc1_y2 <= 11'd0; else if (n_vp[4]) n47_fc1_y2 <= n43_fc1_fc2_d2_r1;
    wire signed [10:0] n48_fc1_tanh_l0_xm = ({11{n_vp[5]}} & n45_fc1_y0) | ({11{n_vp[6]}} & n47_fc1_y2);
    reg signed [10:0] n49_fc1_tanh_l0_xr;
    always @(posedge clk) if (rst) n49_fc1_tanh_l0_xr <= 11'd0; else if ((n_vp[5] | n_vp[6])) n49_fc1_tanh_l0_xr <= n48_fc1_tanh_l0_xm;
    wire signed [10:0] n50_fc1_tanh_ix_x = n49_fc1_tanh_l0_xr;
    wire signed [11:0] n50_fc1_tanh_ix_s = $signed({n50_fc1_tanh_ix_x[10], n50_fc1_tanh_ix_x}) + $signed({8'd0, {4{n50_fc1_tanh_ix_x[10]}}});
    wire signed [7:0] n50_fc1_tanh_ix_t = n50_fc1_tanh_ix_s[11:4];
    wire n50_fc1_tanh_ix_s_unused = &{1'b0, n50_fc1_tanh_ix_s[3:0]};
    wire signed [8:0] n50_fc1_tanh_ix_w = $signed({{1{n50_fc1_tanh_ix_t[7]}}, n50_fc1_tanh_ix_t});
    wire signed [8:0] n50_fc1_tanh_ix_i = (n50_fc1_tanh_ix_w < $signed(9'h1e0)) ? $signed(9'h0) : (n50_fc1_tanh_ix_w > $signed(9'h1f)) ? $signed(9'h3f) : n50_fc1_tanh_ix_w + $signed(9'h20);
    wire [5:0] n50_fc1_tanh_ix = n50_fc1_tanh_ix_i[5:0];
    wire n50_fc1_tanh_ix_i_unused = &{1'b0, n50_fc1_tanh_ix_i[8:6]};
    wire signed [7:0] n51_fc1_tanh_l0_rom;
    reg n51_fc1_tanh_l0_rom_en;
    always @(posedge clk) if (rst) n51_fc1_tanh_l0_rom_en <= 1'b0; else n51_fc1_tanh_l0_rom_en <= (n_vp[5] | n_vp[6]);
    tiny_tanh_rom3_dp u_n51_fc1_tanh_l0_rom (.clk(clk), .en_a(n51_fc1_tanh_l0_rom_en), .addr_a(n50_fc1_tanh_ix), .q_a(n51_fc1_tanh_l0_rom), .en_b(n_vp[6]), .addr_b(n55_fc1_tanh_l1_ar), .q_b(n56_fc1_tanh_l1_rom));
    reg signed [7:0] n52_fc1_tanh_y0;
    always @(posedge clk) if (rst) n52_fc1_tanh_y0 <= 8'd0; else if (n_vp[7]) n52_fc1_tanh_y0 <= n51_fc1_tanh_l0_rom;
    reg signed [7:0] n53_fc1_tanh_y2;
    always @(posedge clk) if (rst) n53_fc1_tanh_y2 <= 8'd0; else if (n_vp[8]) n53_fc1_tanh_y2 <= n51_fc1_tanh_l0_rom;
    wire signed [10:0] n54_fc1_tanh_ix_x = n46_fc1_y1;
    wire signed [11:0] n54_fc1_tanh_ix_s = $signed({n54_fc1_tanh_ix_x[10], n54_fc1_tanh_ix_x}) + $signed({8'd0, {4{n54_fc1_tanh_ix_x[10]}}});
    wire signed [7:0] n54_fc1_tanh_ix_t = n54_fc1_tanh_ix_s[11:4];
    wire n54_fc1_tanh_ix_s_unused = &{1'b0, n54_fc1_tanh_ix_s[3:0]};
    wire signed [8:0] n54_fc1_tanh_ix_w = $signed({{1{n54_fc1_tanh_ix_t[7]}}, n54_fc1_tanh_ix_t});
    wire signed [8:0] n54_fc1_tanh_ix_i = (n54_fc1_tanh_ix_w < $signed(9'h1e0)) ? $signed(9'h0) : (n54_fc1_tanh_ix_w > $signed(9'h1f)) ? $signed(9'h3f) : n54_fc1_tanh_ix_w + $signed(9'h20);
    wire [5:0] n54_fc1_tanh_ix = n54_fc1_tanh_ix_i[5:0];
    wire n54_fc1_tanh_ix_i_unused = &{1'b0, n54_fc1_tanh_ix_i[8:6]};
    reg [5:0] n55_fc1_tanh_l1_ar;
    always @(posedge clk) if (rst) n55_fc1_tanh_l1_ar <= 6'd0; else if (n_vp[5]) n55_fc1_tanh_l1_ar <= $signed(n54_fc1_tanh_ix);
    wire signed [7:0] n56_fc1_tanh_l1_rom;
    reg signed [7:0] n57_fc1_tanh_y1;
    always @(posedge clk) if (rst) n57_fc1_tanh_y1 <= 8'd0; else if (n_vp[7]) n57_fc1_tanh_y1 <= n56_fc1_tanh_l1_rom;
    reg signed [13:0] n58_fc2_u0_ps0;
    always @(posedge clk) if (rst) n58_fc2_u0_ps0 <= 14'd0; else if (n_vp[10]) n58_fc2_u0_ps0 <= n18_fc1_fc2_d0_acc;
    reg signed [13:0] n59_fc2_u0_ps1;
    always @(posedge clk) if (rst) n59_fc2_u0_ps1 <= 14'd0; else if (n_vp[11]) n59_fc2_u0_ps1 <= n30_fc1_fc2_d1_acc;
    wire [13:0] n60_fc2_u0_sum_h;
    tiny_tanh_add #(.W(14), .SUB(0)) u_n60_fc2_u0_sum (.a(n58_fc2_u0_ps0), .b(n59_fc2_u0_ps1), .s(n60_fc2_u0_sum_h));
    wire signed [13:0] n60_fc2_u0_sum = n60_fc2_u0_sum_h;
    wire signed [13:0] n61_fc2_u0_r_x = n60_fc2_u0_sum;
    wire signed [6:0] n61_fc2_u0_r_q = $signed(n61_fc2_u0_r_x[13:7]);
    wire n61_fc2_u0_r_x_unused = &{1'b0, n61_fc2_u0_r_x[6:0]};
    wire signed [9:0] n61_fc2_u0_r = $signed({{3{n61_fc2_u0_r_q[6]}}, n61_fc2_u0_r_q});
    reg signed [9:0] n62_fc2_y0;
    always @(posedge clk) if (n_vp[12]) n62_fc2_y0 <= n61_fc2_u0_r;
    wire n20_fc1_fc2_d0_r2_unused = &{1'b0, n20_fc1_fc2_d0_r2[9], n20_fc1_fc2_d0_r2[8], n20_fc1_fc2_d0_r2[7], n20_fc1_fc2_d0_r2[6], n20_fc1_fc2_d0_r2[5], n20_fc1_fc2_d0_r2[4], n20_fc1_fc2_d0_r2[3], n20_fc1_fc2_d0_r2[2], n20_fc1_fc2_d0_r2[1], n20_fc1_fc2_d0_r2[0]};
    wire n32_fc1_fc2_d1_r2_unused = &{1'b0, n32_fc1_fc2_d1_r2[9], n32_fc1_fc2_d1_r2[8], n32_fc1_fc2_d1_r2[7], n32_fc1_fc2_d1_r2[6], n32_fc1_fc2_d1_r2[5], n32_fc1_fc2_d1_r2[4], n32_fc1_fc2_d1_r2[3], n32_fc1_fc2_d1_r2[2], n32_fc1_fc2_d1_r2[1], n32_fc1_fc2_d1_r2[0]};
    wire n36_fc1_fc2_d2_m_unused = &{1'b0, n36_fc1_fc2_d2_m[12], n36_fc1_fc2_d2_m[11]};
    wire n44_fc1_fc2_d2_r2_unused = &{1'b0, n44_fc1_fc2_d2_r2[9], n44_fc1_fc2_d2_r2[8], n44_fc1_fc2_d2_r2[7], n44_fc1_fc2_d2_r2[6], n44_fc1_fc2_d2_r2[5], n44_fc1_fc2_d2_r2[4], n44_fc1_fc2_d2_r2[3], n44_fc1_fc2_d2_r2[2], n44_fc1_fc2_d2_r2[1], n44_fc1_fc2_d2_r2[0]};

    assign out_data = n62_fc2_y0;
endmodule
`default_nettype wire
